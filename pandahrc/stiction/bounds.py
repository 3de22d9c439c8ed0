"""Input and state bounds of the trajectory MPC (Paper I Eqs. 12-13, Sec. 2.2).

Built from :data:`pandahrc.model.limits.PANDA_LIMITS`: position range with a margin,
velocity and acceleration scaled down ("the joint-acceleration range should be conservative
to never exceed the joints' torque limits"), jerk as the input bound (Eq. 12).

Null-space share (Sec. 2.2): the unit null-space vector has ``|n_i| <= 1``, so the null-space
velocity of Eq. 18 is at most ``alpha`` on any joint and its acceleration at most
``alpha (2 pi / T + r_n)``, with ``r_n`` a bound on the turning rate ``|dn/dt|`` of the unit
vector [1/s]. Subtracting these from the MPC's velocity and acceleration bounds guarantees that
``dq_MPC + dq_NS`` (Eq. 19) stays inside the robot's limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pandahrc.model.limits import PANDA_LIMITS, JointLimits


@dataclass(frozen=True)
class JointBounds:
    """Box bounds per joint (7,), SI: rad, rad/s, rad/s^2, rad/s^3."""

    q_min: np.ndarray
    q_max: np.ndarray
    dq_max: np.ndarray  # symmetric |dq| <= dq_max
    ddq_max: np.ndarray  # symmetric |ddq| <= ddq_max
    dddq_max: np.ndarray  # symmetric |jerk| <= dddq_max (input bound, Eq. 12)

    @classmethod
    def from_limits(
        cls,
        limits: JointLimits = PANDA_LIMITS,
        position_margin: float = 0.05,
        velocity_scale: float = 0.9,
        acceleration_scale: float = 0.5,
        jerk_scale: float = 0.5,
    ) -> JointBounds:
        """Conservative bounds inside the Panda limits."""
        for name, v in (
            ("velocity_scale", velocity_scale),
            ("acceleration_scale", acceleration_scale),
            ("jerk_scale", jerk_scale),
        ):
            if not 0.0 < v <= 1.0:
                raise ValueError(f"{name} must be in (0, 1], got {v}")
        if position_margin < 0.0:
            raise ValueError(f"position_margin must be >= 0, got {position_margin}")
        return cls(
            q_min=limits.q_min + position_margin,
            q_max=limits.q_max - position_margin,
            dq_max=limits.dq_max * velocity_scale,
            ddq_max=limits.ddq_max * acceleration_scale,
            dddq_max=limits.dddq_max * jerk_scale,
        )

    def shrunk_for_nullspace(
        self, alpha: float, period: float, turn_rate: float = 1.0, floor_fraction: float = 0.0
    ) -> JointBounds:
        """Sec. 2.2: leave room for ``dq_NS = n alpha sin(2 pi t / T)`` on every joint.

        ``|dq_NS,i| <= alpha`` and ``|ddq_NS,i| <= alpha (2 pi / period + turn_rate)``. Raises if
        nothing would be left for the MPC, unless ``floor_fraction`` > 0 keeps that fraction of
        each bound (then the guarantee is void; only for runs where the MPC has nothing to do,
        e.g. Exp. 1's pure null-space motion).
        """
        if alpha == 0.0:
            return self
        if not (alpha > 0.0 and period > 0.0 and turn_rate >= 0.0):
            raise ValueError(
                f"need alpha > 0, period > 0, turn_rate >= 0 (got {alpha}, {period}, {turn_rate})"
            )
        dq = self.dq_max - alpha
        ddq = self.ddq_max - alpha * (2.0 * math.pi / period + turn_rate)
        if floor_fraction > 0.0:
            dq = np.maximum(dq, floor_fraction * self.dq_max)
            ddq = np.maximum(ddq, floor_fraction * self.ddq_max)
        if np.any(dq <= 0.0) or np.any(ddq <= 0.0):
            raise ValueError(
                f"null-space motion alpha={alpha} rad/s with period {period} s leaves no "
                f"velocity/acceleration for the MPC (dq bound {dq.round(3).tolist()}, "
                f"ddq bound {ddq.round(3).tolist()})"
            )
        return JointBounds(self.q_min, self.q_max, dq, ddq, self.dddq_max)
