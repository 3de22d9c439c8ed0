"""Initial joint configuration for a scenario: the EE at a given position with Q_READY's EE orientation.

Damped least squares on :class:`pandahrc.model.dynamics.RobotModel` (position and orientation
error, ``dq = J^T (J J^T + lambda^2 I)^-1 e``), started from ``Q_READY`` and clipped to the joint
limits; a null-space pull toward the start keeps the posture close to it.
"""

from __future__ import annotations

import numpy as np

from pandahrc.control.cartesian_impedance import damped_pinv
from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import PANDA_LIMITS, Q_READY


def _rotation_error(R: np.ndarray, R_d: np.ndarray) -> np.ndarray:
    """Axis-angle vector of ``R_d R^T`` (base frame) [rad]."""
    E = R_d @ R.T
    cos = np.clip(0.5 * (np.trace(E) - 1.0), -1.0, 1.0)
    angle = float(np.arccos(cos))
    axis = np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
    s = np.linalg.norm(axis)
    return np.zeros(3) if s < 1e-12 else axis / s * angle


def ee_start_configuration(
    model: RobotModel,
    position: np.ndarray,
    q_start: np.ndarray | None = None,
    iterations: int = 300,
    damping: float = 0.01,
    tol: float = 1e-6,
) -> np.ndarray:
    """Joint angles putting the EE at ``position`` with the EE orientation it has at ``Q_READY``.

    Raises ValueError if the position is not reached within 1 mm (outside the workspace).
    """
    q0 = Q_READY.copy() if q_start is None else np.asarray(q_start, dtype=float).copy()
    _, R_d = model.ee_pose(Q_READY)
    q = q0.copy()
    target = np.asarray(position, dtype=float)
    for _ in range(iterations):
        p, R = model.ee_pose(q)
        err = np.concatenate([target - p, _rotation_error(R, R_d)])
        if np.linalg.norm(err) < tol:
            break
        J = model.jacobian(q)
        Jp = damped_pinv(J, damping)
        dq = Jp @ err + (np.eye(7) - Jp @ J) @ (0.02 * (q0 - q))
        q = np.clip(q + dq, PANDA_LIMITS.q_min + 1e-3, PANDA_LIMITS.q_max - 1e-3)
    p, _ = model.ee_pose(q)
    if np.linalg.norm(p - target) > 1e-3:
        raise ValueError(
            f"EE position {target.tolist()} not reached (error {np.linalg.norm(p - target):.4f} m)"
        )
    return q
