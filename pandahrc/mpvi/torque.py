"""The Cartesian impedance torque shell of MPVI: ``tau = J^T F + null-space posture + C dq``, rate-limited.

The same law as :class:`pandahrc.control.cartesian_impedance.CartesianImpedance` (thesis Eq. 2.31,
Paper II Eqs. 1-3; the test ``test_mpvi_controller`` checks equality), written for the 1 kHz
budget of MPVI with two algebraically identical shortcuts:

- orientation error ``e_rot = -R vec(q^-1 q_d)`` from the rotation matrix ``E = R^T R_d``:
  ``vec = [E21 - E12, E02 - E20, E10 - E01] / (4 w)``, ``w = sqrt(1 + tr E) / 2`` (the short
  rotation, as the sign flip of ``q_d`` does; the quaternion path is used when ``w < 0.1``);
- null-space projector applied to a vector with the push-through identity
  ``J^T J^T# y = J^T (J J^T + l^2 I_6)^-1 J y`` (a 6x6 Cholesky solve instead of a 7x7 inverse).

The stiffness and damping act per axis on the stacked 6-vectors (one product each) and the rate
limit is ``min(max(.))`` (numpy's ``clip`` costs twice as much on 7 values).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg.lapack import dposv

from pandahrc.control.cartesian_impedance import ImpedanceGains
from pandahrc.control.orientation import matrix_from_quat, orientation_error
from pandahrc.mpvi.torque_kernel import impedance_torque


class ImpedanceTorque:
    """``compute(q, dq, J, p, R, coriolis, p_d, v_d, F_ff) -> (tau, F)``; see the module docstring."""

    def __init__(self, gains: ImpedanceGains, pinv_damping: float = 0.2, compiled: bool = True) -> None:
        self.pinv_damping = float(pinv_damping)
        self.compiled = bool(compiled)
        self.set_gains(gains)
        self._tau_prev = np.zeros(7)
        self._q_ns = np.zeros(7)
        self._R_d = np.eye(3)
        self._q_d = np.array([0.0, 0.0, 0.0, 1.0])
        self._reg = (self.pinv_damping**2) * np.eye(6)

    def set_gains(self, gains: ImpedanceGains) -> None:
        self.gains = gains
        self._K = np.asarray(gains.stiffness, dtype=float).copy()
        self._D = gains.damping_vector().astype(float).copy()
        self._kn = float(gains.nullspace_stiffness)
        self._dn = gains.nullspace_damping_value()
        self._step = float(gains.delta_tau_max)

    def reset(self, q: np.ndarray, orientation_d: np.ndarray) -> None:
        """Zero torque history (libfranka starts from 0), posture = ``q``."""
        self._tau_prev = np.zeros(7)
        self._q_ns = np.asarray(q, dtype=float).copy()
        self.set_orientation(orientation_d)

    def set_orientation(self, orientation_d: np.ndarray) -> None:
        self._q_d = np.asarray(orientation_d, dtype=float) / np.linalg.norm(orientation_d)
        self._R_d = matrix_from_quat(self._q_d)

    def compute(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        J: np.ndarray,
        p: np.ndarray,
        R: np.ndarray,
        coriolis: np.ndarray,
        p_d: np.ndarray,
        v_d: np.ndarray,
        force_ff: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``tau`` (7,) [Nm] and ``F = -K e - D (J dq - [v_d, 0]) + [F_ff, 0]`` (6,) [N; Nm].

        By :func:`pandahrc.mpvi.torque_kernel.impedance_torque` (one compiled call) unless
        ``compiled`` is off or the kernel declines (orientation error near pi, failed Cholesky);
        then by :meth:`compute_numpy`."""
        if self.compiled:
            tau, F = np.empty(7), np.empty(6)
            if impedance_torque(
                q, dq, J, p, R, coriolis, p_d, v_d, force_ff, self._R_d, self._K, self._D,
                self._kn, self._dn, self._q_ns, self.pinv_damping**2, self._tau_prev, self._step, tau, F,
            ):  # fmt: skip
                self._tau_prev = tau
                return tau, F
        return self.compute_numpy(q, dq, J, p, R, coriolis, p_d, v_d, force_ff)

    def compute_numpy(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        J: np.ndarray,
        p: np.ndarray,
        R: np.ndarray,
        coriolis: np.ndarray,
        p_d: np.ndarray,
        v_d: np.ndarray,
        force_ff: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`compute` in numpy (the readable version and the tests' oracle)."""
        twist = J @ dq
        E = (R.T @ self._R_d).tolist()
        w2 = 1.0 + E[0][0] + E[1][1] + E[2][2]
        err = np.empty(6)  # -e: [p_d - p, -e_rot]
        np.subtract(p_d, p, out=err[:3])
        if w2 > 0.04:
            s = 0.5 / math.sqrt(w2)
            vec = np.array([(E[2][1] - E[1][2]) * s, (E[0][2] - E[2][0]) * s, (E[1][0] - E[0][1]) * s])
            np.dot(R, vec, out=err[3:])
        else:
            np.negative(orientation_error(R, self._q_d), out=err[3:])
        twist[:3] -= v_d
        F = self._K * err
        F -= self._D * twist
        F[:3] += force_ff
        y = self._kn * (self._q_ns - q)
        y -= self._dn * dq
        x, info = dposv(J @ J.T + self._reg, J @ y)[1:]
        if info != 0:
            x = np.linalg.solve(J @ J.T + self._reg, J @ y)
        tau = J.T @ (F - x)
        tau += y
        tau += coriolis
        step = tau - self._tau_prev
        np.minimum(np.maximum(step, -self._step, out=step), self._step, out=step)
        tau = self._tau_prev + step
        self._tau_prev = tau
        return tau, F
