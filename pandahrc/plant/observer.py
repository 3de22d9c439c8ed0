"""Generalized momentum observer for the external joint torque (Paper II Sec. 3.1).

Continuous form (De Luca et al.): with ``p = M dq`` and link-side joint torques ``tau_J``,

    r = K_O ( p(t) - p(0) - int_0^t (tau_J + C^T dq - g + r) ds ),     dr/dt = K_O (tau_ext - r)

so ``r`` is a first-order (bandwidth ``K_O`` rad/s) estimate of the external torque. Its output
is then low-pass filtered once more (first order, ``cutoff`` Hz) like libfranka's
``tau_ext_hat_filtered``. The external wrench at the EE is ``F = (J^T)# r`` (Paper II Eq. 9),
with a damped pseudo-inverse so it stays bounded near singularities.

Sign: force/torque exerted ON the robot (the algorithms' convention). The libfranka topic
sign (robot on environment) is applied only in :mod:`pandahrc.ros.conventions`.
"""

from __future__ import annotations

import numpy as np

from pandahrc.model.dynamics import Dynamics


class MomentumObserver:
    """Discrete momentum observer + output filter. Real-time safe ``update``."""

    def __init__(self, gain: float = 150.0, cutoff_hz: float = 100.0, dt: float = 1e-3) -> None:
        if gain <= 0 or not np.isfinite(gain):
            raise ValueError(f"observer gain must be > 0, got {gain}")
        if cutoff_hz <= 0 or not np.isfinite(cutoff_hz):
            raise ValueError(f"observer cutoff must be > 0 Hz, got {cutoff_hz}")
        self.gain = gain
        self.dt = dt
        # cutoff >= 1 kHz disables the filter, as libfranka's kMaxCutoffFrequency
        self.alpha = 1.0 if cutoff_hz >= 1000.0 else dt / (dt + 1.0 / (2.0 * np.pi * cutoff_hz))
        self._integral = np.zeros(7)
        self._p0 = np.zeros(7)
        self.residual = np.zeros(7)
        self.filtered = np.zeros(7)

    def reset(self, dynamics: Dynamics, dq: np.ndarray) -> None:
        self._p0 = dynamics.M @ dq
        self._integral = np.zeros(7)
        self.residual = np.zeros(7)
        self.filtered = np.zeros(7)

    def update(self, dynamics: Dynamics, dq: np.ndarray, tau_J: np.ndarray) -> np.ndarray:
        """One step with the state after the physics step; returns the filtered estimate [Nm]."""
        assert dynamics.C is not None, "the observer needs compute(..., coriolis_matrix=True)"
        p = dynamics.M @ dq
        self._integral += (tau_J + dynamics.C.T @ dq - dynamics.g + self.residual) * self.dt
        self.residual = self.gain * (p - self._p0 - self._integral)
        self.filtered += self.alpha * (self.residual - self.filtered)
        return self.filtered


_EYE6 = np.eye(6)


def wrench_from_joint_torque(J: np.ndarray, tau: np.ndarray, damping: float = 0.01) -> np.ndarray:
    """``F = (J J^T + lambda^2 I)^-1 J tau``: least-squares wrench with ``J^T F = tau`` (Paper II Eq. 9)."""
    return np.linalg.solve(J @ J.T + (damping * damping) * _EYE6, J @ tau)
