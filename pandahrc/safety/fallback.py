"""The documented safe actions used when a safety QP is infeasible or fails, and their count.

A failed QP (solver status not solved, a solution that violates its own rows by more than the
tolerance, non-finite numbers, a degenerate barrier) never lets an unchecked command through:

- Cartesian mode (:class:`StandstillFallback`): *maximum damping toward standstill*,
  ``tau = C(q, dq) dq - D_j dq`` (joint damping ``D_j``, the robot adds gravity). It is
  dissipative (no stiffness, no target, so no energy is injected and the tank is not drawn),
  and brings the arm to rest; a braking robot is what the braking-distance barrier of Eq. 31
  assumes is always available. The nominal command is discarded for that cycle.
- Null-space mode (:class:`NullspaceShutdownFallback`): *shut the null-space motion down*
  (Paper V Sec. 6: "a hypothetical infeasibility ... would indicate ... a safety shutdown of the
  null-space motion"): ``k_n' = min_gain`` (Eq. 44 kept strict), ``d_n' = d_fallback``; the
  main Cartesian task is untouched. Lowering the stiffness returns energy to the tank and the
  damping only dissipates, so the tank cannot be emptied by it.

Each use is counted with its reason (:class:`FallbackCounter`) and reported on the status topic.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from pandahrc.safety.parameters import FallbackParameters


class FallbackCounter:
    """How often and why a fallback was used."""

    def __init__(self) -> None:
        self.count = 0
        self.reasons: Counter[str] = Counter()
        self.last_reason = ""

    def record(self, reason: str) -> None:
        self.count += 1
        self.reasons[reason] += 1
        self.last_reason = reason

    def reset(self) -> None:
        self.count = 0
        self.reasons.clear()
        self.last_reason = ""


class StandstillFallback:
    """``tau = C dq - D_j dq`` [Nm]: maximum joint damping toward standstill."""

    def __init__(self, params: FallbackParameters | None = None) -> None:
        self.params = params or FallbackParameters()
        self.params.check()
        self.damping = np.asarray(self.params.joint_damping, dtype=float).copy()
        self.counter = FallbackCounter()

    def torque(self, dq: np.ndarray, coriolis: np.ndarray, reason: str) -> np.ndarray:
        self.counter.record(reason)
        return coriolis - self.damping[: dq.shape[0]] * dq


class NullspaceShutdownFallback:
    """``z = [k_min - k_n, d_fb - d_n]``: null-space stiffness to its floor, damping to ``d_fb``."""

    def __init__(self, params: FallbackParameters | None = None) -> None:
        self.params = params or FallbackParameters()
        self.params.check()
        self.counter = FallbackCounter()

    def variation(self, k_n: float, d_n: float, min_gain: float, reason: str) -> np.ndarray:
        self.counter.record(reason)
        return np.array([min_gain - k_n, self.params.nullspace_damping - d_n])
