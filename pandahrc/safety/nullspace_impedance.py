"""Paper V's nominal controller: Cartesian impedance (Eq. 14) plus null-space impedance (Eq. 15).

``tau = J^T (K dxi - D xi_dot) + C dq + N^T (k_n Z (q_D - q) - d_n v_N)`` (user torque, the robot
adds gravity), with ``q_D`` from Eq. 16 (:class:`pandahrc.safety.posture.MidRangePosture`) for the
current Cartesian reference, tracked a few iterations per cycle. The Cartesian part is
:class:`pandahrc.control.CartesianImpedance` with its own null-space term switched off. ``k_n = 0``
gives the "no null-space motion" comparison of Paper V Fig. 4 (only the null-space damping acts).

Decoupling (``decouple=True``): Sec. 2.2 notes that fully decoupled task and null-space dynamics
need a compensation of the cross terms (Ott et al. 2008). Here the Cartesian force gets
``-M_xi dJ dq`` (dynamics computed with ``drift=True``), so that with ``tau = J^T F + C dq + tau_ns``
and a dynamically consistent ``tau_ns`` the EE acceleration is ``xi_ddot = M_xi^-1 (F_imp + F_ext)``,
independent of the null-space velocity (the velocity-product term ``dJ dq`` of a moving null space
would otherwise push the EE). Without it the null-space motion that the filter changes moves the EE.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from scipy.linalg.lapack import dposv

from pandahrc.control.cartesian_impedance import CartesianImpedance, ImpedanceGains, ImpedanceInputs
from pandahrc.control.orientation import matrix_from_quat
from pandahrc.model.dynamics import Dynamics
from pandahrc.safety.nullspace_coordinates import NullspaceTerms, nullspace_terms, nullspace_torque
from pandahrc.safety.posture import MidRangePosture


def ramp_gain(t: float, schedule: tuple[float, float] | None) -> float:
    """The share of ``k_n`` acting at ``t`` [s] for ``schedule = (t0, T)``: 0 before ``t0``, a raised
    cosine over ``T`` s (a step for ``T = 0``), then 1; 1 without a schedule."""
    if schedule is None:
        return 1.0
    t0, T = schedule
    if T <= 0.0:
        return 1.0 if t >= t0 else 0.0
    s = min(max((t - t0) / T, 0.0), 1.0)
    return float(0.5 - 0.5 * np.cos(np.pi * s))


def ramp_schedule(values: Sequence[float]) -> tuple[float, float] | None:
    """``(t0, T)`` of a ``nullspace_ramp`` parameter (``[]``: none; ``ValueError`` otherwise)."""
    if len(values) == 0:
        return None
    if len(values) != 2 or float(values[1]) < 0.0:
        raise ValueError("nullspace_ramp needs [start, duration >= 0] [s] or []")
    return float(values[0]), float(values[1])


class PostureTask:
    """The null-space part of Paper V's nominal: Eq. 15 toward ``q_D`` of Eq. 16, and the decoupling.

    ``torque`` returns what is added to a Cartesian impedance's torque:
    ``N^T (k_n Z (q_D - q) - d_n v_N)`` and, with ``decouple``, ``-J^T M_xi dJ dq`` (the
    dynamics need ``drift=True``).
    """

    def __init__(
        self,
        nullspace_stiffness: float,
        nullspace_damping: float,
        posture: MidRangePosture | None = None,
        posture_iterations: int = 2,
        decouple: bool = True,
    ) -> None:
        self.k_n = float(nullspace_stiffness)
        self.d_n = float(nullspace_damping)
        self.posture = posture or MidRangePosture()
        self.posture_iterations = posture_iterations
        self.decouple = decouple
        self.q_desired: np.ndarray | None = None
        self._Z: np.ndarray | None = None

    def reset(self, q: np.ndarray, position_d: np.ndarray, orientation_d: np.ndarray) -> None:
        """``q_D`` solved for the pose ``(position_d, orientation_d)`` from ``q``."""
        self.q_desired = self.posture.solve(position_d, matrix_from_quat(orientation_d), q).q
        self._Z = None

    def torque(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        dynamics: Dynamics,
        position_d: np.ndarray,
        orientation_d: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, NullspaceTerms]:
        """``(added torque, N^T (k_n Z dq_D - d_n v_N), terms)``; ``q_D`` tracked toward the pose."""
        assert self.q_desired is not None, "reset() first"
        self.q_desired = self.posture.track(
            position_d, matrix_from_quat(orientation_d), self.q_desired, self.posture_iterations
        ).q
        terms = nullspace_terms(dynamics.J, dynamics.M, dq, self._Z)
        self._Z = terms.Z
        tau_ns = nullspace_torque(terms, self.k_n, self.d_n, self.q_desired - q)
        tau = tau_ns
        if self.decouple:
            J = dynamics.J
            G = J @ dposv(dynamics.M, J.T)[1]  # M_xi^-1
            tau = tau - J.T @ dposv(G, dynamics.dJ_dq)[1]  # J^T (-M_xi dJ dq)
        return tau, tau_ns, terms


class NullspaceImpedanceOutputs(NamedTuple):
    tau: np.ndarray  # (7,) total nominal torque without gravity [Nm]
    tau_nullspace: np.ndarray  # (7,) N^T (k_n Z dq - d_n v_N) (Eq. 15) [Nm]
    q_desired: np.ndarray  # (7,) q_D (Eq. 16) [rad]
    pose_error: np.ndarray  # (6,) dxi = xi_d - xi [m; rad]
    terms: NullspaceTerms


class NullspaceImpedance:
    """A Cartesian impedance with its own null-space term off, plus :class:`PostureTask`."""

    def __init__(
        self,
        stiffness: np.ndarray,
        damping: np.ndarray | None,
        nullspace_stiffness: float,
        nullspace_damping: float,
        posture: MidRangePosture | None = None,
        posture_iterations: int = 2,
        decouple: bool = True,
    ) -> None:
        gains = ImpedanceGains(
            stiffness=np.asarray(stiffness, dtype=float),
            damping=None if damping is None else np.asarray(damping, dtype=float),
            nullspace_stiffness=0.0,
            nullspace_damping=0.0,
            delta_tau_max=1e9,
        )
        self.cartesian = CartesianImpedance(gains)
        self.task = PostureTask(nullspace_stiffness, nullspace_damping, posture, posture_iterations, decouple)

    @property
    def k_n(self) -> float:
        return self.task.k_n

    @k_n.setter
    def k_n(self, value: float) -> None:
        self.task.k_n = float(value)

    @property
    def q_desired(self) -> np.ndarray | None:
        return self.task.q_desired

    def reset(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        dynamics: Dynamics,
        position_d: np.ndarray,
        orientation_d: np.ndarray,
    ) -> None:
        self.cartesian.reset(ImpedanceInputs(q, dq, dynamics, position_d, orientation_d))
        self.task.reset(q, position_d, orientation_d)

    def compute(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        dynamics: Dynamics,
        position_d: np.ndarray,
        orientation_d: np.ndarray,
    ) -> NullspaceImpedanceOutputs:
        out = self.cartesian.compute(ImpedanceInputs(q, dq, dynamics, position_d, orientation_d))
        added, tau_ns, terms = self.task.torque(q, dq, dynamics, position_d, orientation_d)
        assert self.task.q_desired is not None
        return NullspaceImpedanceOutputs(
            out.tau + added, tau_ns, self.task.q_desired.copy(), -out.error, terms
        )
