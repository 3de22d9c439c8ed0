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

from typing import NamedTuple

import numpy as np
from scipy.linalg.lapack import dposv

from pandahrc.control.cartesian_impedance import CartesianImpedance, ImpedanceGains, ImpedanceInputs
from pandahrc.control.orientation import matrix_from_quat
from pandahrc.model.dynamics import Dynamics
from pandahrc.safety.nullspace_coordinates import NullspaceTerms, nullspace_terms, nullspace_torque
from pandahrc.safety.posture import MidRangePosture


class NullspaceImpedanceOutputs(NamedTuple):
    tau: np.ndarray  # (7,) total nominal torque without gravity [Nm]
    tau_nullspace: np.ndarray  # (7,) N^T (k_n Z dq - d_n v_N) (Eq. 15) [Nm]
    q_desired: np.ndarray  # (7,) q_D (Eq. 16) [rad]
    pose_error: np.ndarray  # (6,) dxi = xi_d - xi [m; rad]
    terms: NullspaceTerms


class NullspaceImpedance:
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
        self.k_n = float(nullspace_stiffness)
        self.d_n = float(nullspace_damping)
        self.posture = posture or MidRangePosture()
        self.posture_iterations = posture_iterations
        self.decouple = decouple
        self.q_desired: np.ndarray | None = None
        self._Z: np.ndarray | None = None

    def reset(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        dynamics: Dynamics,
        position_d: np.ndarray,
        orientation_d: np.ndarray,
    ) -> None:
        self.cartesian.reset(ImpedanceInputs(q, dq, dynamics, position_d, orientation_d))
        self.q_desired = self.posture.solve(position_d, matrix_from_quat(orientation_d), q).q
        self._Z = None

    def compute(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        dynamics: Dynamics,
        position_d: np.ndarray,
        orientation_d: np.ndarray,
    ) -> NullspaceImpedanceOutputs:
        assert self.q_desired is not None, "reset() first"
        self.q_desired = self.posture.track(
            position_d, matrix_from_quat(orientation_d), self.q_desired, self.posture_iterations
        ).q
        out = self.cartesian.compute(ImpedanceInputs(q, dq, dynamics, position_d, orientation_d))
        terms = nullspace_terms(dynamics.J, dynamics.M, dq, self._Z)
        self._Z = terms.Z
        tau_ns = nullspace_torque(terms, self.k_n, self.d_n, self.q_desired - q)
        tau = out.tau + tau_ns
        if self.decouple:
            J = dynamics.J
            G = J @ dposv(dynamics.M, J.T)[1]  # M_xi^-1
            tau = tau - J.T @ dposv(G, dynamics.dJ_dq)[1]  # J^T (-M_xi dJ dq)
        return NullspaceImpedanceOutputs(tau, tau_ns, self.q_desired.copy(), -out.error, terms)
