"""Cartesian impedance control: franka_ros ``cartesian_impedance_example_controller``.

Implements thesis Eq. 2.31 / Paper II Eqs. 1-3 (user torque, gravity excluded because the
robot adds it):

    e     = [p - p_d ; e_rot(R, q_d)]                           pose error [m; rad]
    F     = -K e - D (J dq - v_d) + F_ff                        Cartesian force [N; Nm]
    tau_t = J^T F                                               task torque
    tau_n = (I - J^T J^T#) (k_n (q_n - q) + d_n (dq_n - dq))    null-space posture (thesis Eq. 2.34)
    tau   = tau_t + tau_n + C dq                                Coriolis compensation
    tau  <- tau_prev + clip(tau - tau_prev, +-dtau_max h)       torque-rate saturation

with ``D = 2 sqrt(K)`` (damping ratio 1 for unit mass) unless given, ``d_n = 2 sqrt(k_n)``, and
``J^T#`` the damped pseudo-inverse of ``J^T`` (damping ``pinv_damping``). ``dq_n`` is a desired
null-space joint velocity (0 unless given): Paper I's stiction-avoiding motion (Eq. 18) carried
over to the torque interface, with ``q_n`` its integral (see the impedance controller node).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from pandahrc.control.base import ControlLaw
from pandahrc.control.orientation import orientation_error
from pandahrc.model.dynamics import Dynamics

_EYE6 = np.eye(6)


def damped_pinv(A: np.ndarray, damping: float) -> np.ndarray:
    """Damped least-squares pseudo-inverse ``A^T (A A^T + lambda^2 I)^-1``."""
    return A.T @ np.linalg.inv(A @ A.T + (damping**2) * np.eye(A.shape[0]))


@dataclass
class ImpedanceGains:
    """Stiffness/damping (diagonal), SI: translation N/m, Ns/m; rotation Nm/rad, Nms/rad."""

    stiffness: np.ndarray = field(default_factory=lambda: np.array([200.0] * 3 + [10.0] * 3))
    damping: np.ndarray | None = None  # None -> 2 sqrt(K)
    nullspace_stiffness: float = 0.5  # Nm/rad
    nullspace_damping: float | None = None  # None -> 2 sqrt(k_n)
    delta_tau_max: float = 1.0  # Nm per 1 ms cycle (= 1000 Nm/s, libfranka kMaxTorqueRate)

    def damping_vector(self) -> np.ndarray:
        return 2.0 * np.sqrt(self.stiffness) if self.damping is None else np.asarray(self.damping)

    def nullspace_damping_value(self) -> float:
        if self.nullspace_damping is None:
            return 2.0 * float(np.sqrt(self.nullspace_stiffness))
        return float(self.nullspace_damping)


class ImpedanceInputs(NamedTuple):
    """One cycle's inputs."""

    q: np.ndarray  # (7,) rad
    dq: np.ndarray  # (7,) rad/s
    dynamics: Dynamics  # model terms at (q, dq)
    position_d: np.ndarray  # (3,) m
    orientation_d: np.ndarray  # (4,) [x, y, z, w]
    twist_d: np.ndarray | None = None  # (6,) desired EE twist [m/s; rad/s]
    force_ff: np.ndarray | None = None  # (6,) feed-forward wrench [N; Nm]
    q_nullspace: np.ndarray | None = None  # (7,) posture target; None -> the one set at reset
    dq_nullspace: np.ndarray | None = None  # (7,) desired null-space joint velocity [rad/s]; None -> 0


class ImpedanceOutputs(NamedTuple):
    """One cycle's outputs; every field says its formula."""

    tau: np.ndarray  # (7,) commanded torque w/o gravity, rate-saturated [Nm]
    tau_task: np.ndarray  # (7,) J^T F [Nm]
    tau_nullspace: np.ndarray  # (7,) null-space posture torque [Nm]
    force: np.ndarray  # (6,) F = -K e - D (J dq - v_d) + F_ff [N; Nm]
    error: np.ndarray  # (6,) e = [p - p_d; e_rot] [m; rad]
    twist: np.ndarray  # (6,) J dq [m/s; rad/s]


class CartesianImpedance(ControlLaw[ImpedanceInputs, ImpedanceOutputs]):
    """Cartesian impedance with null-space posture, Coriolis compensation and rate limiting."""

    def __init__(self, gains: ImpedanceGains | None = None, pinv_damping: float = 0.2) -> None:
        self.gains = gains or ImpedanceGains()
        self.pinv_damping = pinv_damping
        self._tau_prev = np.zeros(7)
        self._q_ns = np.zeros(7)

    def reset(self, inputs: ImpedanceInputs) -> None:
        """Start from zero torque (libfranka recommends tau_d = 0 at start); posture = current q."""
        self._tau_prev = np.zeros(7)
        self._q_ns = np.asarray(inputs.q, dtype=float).copy()

    def set_previous_torque(self, tau: np.ndarray) -> None:
        """Bumpless hand-over from another law: rate limiting starts from ``tau``."""
        self._tau_prev = np.asarray(tau, dtype=float).copy()

    def compute(self, inputs: ImpedanceInputs) -> ImpedanceOutputs:
        dyn = inputs.dynamics
        g = self.gains
        K = np.asarray(g.stiffness, dtype=float)
        D = g.damping_vector()
        J = dyn.J
        twist = J @ inputs.dq
        error = np.concatenate(
            [dyn.position - inputs.position_d, orientation_error(dyn.rotation, inputs.orientation_d)]
        )
        v_d = np.zeros(6) if inputs.twist_d is None else inputs.twist_d
        force = -K * error - D * (twist - v_d)
        if inputs.force_ff is not None:
            force = force + inputs.force_ff
        tau_task = J.T @ force
        q_ns = self._q_ns if inputs.q_nullspace is None else inputs.q_nullspace
        k_n = g.nullspace_stiffness
        # posture spring-damper; with a desired null-space velocity (Paper I Eq. 18 fed to an
        # impedance law) the damper acts on the velocity error dq_ns_d - dq
        dq_err = -inputs.dq if inputs.dq_nullspace is None else inputs.dq_nullspace - inputs.dq
        posture = k_n * (q_ns - inputs.q) + g.nullspace_damping_value() * dq_err
        # (I - J^T J^T#) v with J^T# = J (J^T J + l^2 I)^-1 = (J J^T + l^2 I)^-1 J (push-through
        # identity): a 6x6 solve on one vector instead of forming the 7x7 projector
        lam2 = self.pinv_damping * self.pinv_damping
        tau_ns = posture - J.T @ np.linalg.solve(J @ J.T + lam2 * _EYE6, J @ posture)
        tau = tau_task + tau_ns + dyn.coriolis
        step = g.delta_tau_max
        tau = self._tau_prev + np.clip(tau - self._tau_prev, -step, step)
        self._tau_prev = tau
        return ImpedanceOutputs(tau, tau_task, tau_ns, force, error, twist)
