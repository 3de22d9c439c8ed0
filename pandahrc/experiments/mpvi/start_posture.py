"""Initial joint configuration for a scenario: the EE at a given position with Q_READY's EE orientation.

:func:`pandahrc.model.inverse_kinematics.solve_pose` started from ``Q_READY`` (or the given
start), with the null-space pull toward that start keeping the posture close to it.
"""

from __future__ import annotations

import numpy as np

from pandahrc.model.dynamics import RobotModel
from pandahrc.model.inverse_kinematics import solve_pose
from pandahrc.model.limits import Q_READY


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
    target = np.asarray(position, dtype=float)
    got = solve_pose(
        model,
        target,
        R_d,
        q0,
        q0,
        iterations=iterations,
        damping=damping,
        k_null=0.02,
        margin=1e-3,
        stop=(tol, tol),
        tolerance=(1e-3, np.inf),
        projector="damped",
    )
    if not got.converged:
        raise ValueError(f"EE position {target.tolist()} not reached (error {got.position_error:.4f} m)")
    return got.q
