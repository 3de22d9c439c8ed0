"""Joint configurations for an EE pose: the project's one inverse-kinematics solver and rotation error.

Damped least squares with a null-space preference (Siciliano & Khatib; Paper I Eq. 1,
``q = K^-1(xi)``):

.. math::

    e = \\begin{bmatrix} p_d - p(q) \\\\ \\log(R_d R(q)^T) \\end{bmatrix}, \\quad
    \\Delta q = J^T (J J^T + \\lambda^2 I)^{-1} e + k_n N (q_{pref} - q), \\quad
    N = I - J^+ J,

    q \\leftarrow \\mathrm{clip}(q + \\Delta q,\\ q_{min} + m,\\ q_{max} - m)

(base frame, [m; rad]). :func:`solve_pose` iterates from one start; :func:`solve_redundant`
tries several starts (the current configuration, mid-range, seeded random) and, among the
converged solutions of the 7-DOF family, keeps the one nearest ``q_pref`` in range-weighted
distance (so the robot does not swing its elbow). The rotation error is ``pin.log3`` everywhere
(:func:`rotation_error`); the impedance laws' own orientation error (thesis Eq. 2.31, the unit
quaternion's vector part) is a law's, in :mod:`pandahrc.control.orientation`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import PANDA_LIMITS

PROJECTORS = ("exact", "damped")


def rotation_error(R: np.ndarray, R_d: np.ndarray) -> np.ndarray:
    """``log(R_d R^T)``: the rotation from ``R`` to ``R_d`` as a base-frame rotation vector [rad]."""
    return np.asarray(pin.log3(R_d @ R.T), dtype=float)


class PoseSolution(NamedTuple):
    q: np.ndarray  # (7,) [rad]
    position_error: float  # |p_d - p(q)| [m]
    orientation_error: float  # |log(R_d R(q)^T)| [rad]
    converged: bool  # within the acceptance tolerance
    candidates: int = 1  # converged starts compared (solve_redundant)


def solve_pose(
    model: RobotModel,
    position: np.ndarray,
    rotation: np.ndarray,
    q_start: np.ndarray,
    q_pref: np.ndarray | None = None,
    *,
    iterations: int = 300,
    damping: float = 0.05,
    k_null: float = 0.05,
    margin: float = 0.1,
    stop: tuple[float, float] = (1e-6, 1e-5),
    tolerance: tuple[float, float] = (1e-4, 1e-3),
    projector: str = "exact",
) -> PoseSolution:
    """Iterate the damped least-squares step from ``q_start`` (clipped into the limits less
    ``margin``) until the position / orientation errors are below ``stop`` [m, rad] or
    ``iterations`` run out; ``converged`` if they are below ``tolerance``. ``q_pref`` (default
    ``q_start``) is the null-space preference. ``projector``: ``"exact"`` is ``N = I - J^+ J``;
    ``"damped"`` is ``I - J^# J`` with the damped inverse of the step, which leaks a little of
    the preference into the task space (negligible for a small ``lambda``; the Paper VI scenarios'
    start postures are defined with it)."""
    if projector not in PROJECTORS:
        raise ValueError(f"projector must be one of {', '.join(PROJECTORS)}, got {projector!r}")
    lo, hi = PANDA_LIMITS.q_min + margin, PANDA_LIMITS.q_max - margin
    p_d = np.asarray(position, dtype=float)
    R_d = np.asarray(rotation, dtype=float)
    q = np.clip(np.asarray(q_start, dtype=float), lo, hi)
    pref = q.copy() if q_pref is None else np.asarray(q_pref, dtype=float)
    ep = er = np.inf
    for _ in range(iterations):
        p, R = model.ee_pose(q)
        e = np.concatenate([p_d - p, rotation_error(R, R_d)])
        ep, er = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
        if ep < stop[0] and er < stop[1]:
            break
        J = model.jacobian(q)
        if projector == "exact":
            step = J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(6), e)
            q = np.clip(q + step + k_null * (np.eye(7) - np.linalg.pinv(J) @ J) @ (pref - q), lo, hi)
        else:
            J_pinv = J.T @ np.linalg.inv(J @ J.T + damping**2 * np.eye(6))
            q = np.clip(q + J_pinv @ e + (np.eye(7) - J_pinv @ J) @ (k_null * (pref - q)), lo, hi)
    else:
        p, R = model.ee_pose(q)
        e = np.concatenate([p_d - p, rotation_error(R, R_d)])
        ep, er = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
    return PoseSolution(q, ep, er, ep <= tolerance[0] and er <= tolerance[1])


def solve_redundant(
    model: RobotModel,
    position: np.ndarray,
    rotation: np.ndarray,
    q_current: np.ndarray,
    prefer: str = "current",
    seed: int = 0,
    random_seeds: int = 4,
    iterations: int = 300,
    damping: float = 0.05,
    k_null: float = 0.05,
    margin: float = 0.1,
    tolerance: tuple[float, float] = (1e-4, 1e-3),
) -> PoseSolution:
    """A configuration for the pose chosen among the redundant solutions (module docstring):
    ``prefer="current"`` the nearest to ``q_current``, ``"mid"`` to the joint mid-range; the
    closest non-converged result (``converged=False``) if no start converges."""
    if prefer not in ("current", "mid"):
        raise ValueError("prefer must be 'current' or 'mid'")
    q_cur = np.asarray(q_current, dtype=float)
    q_pref = q_cur if prefer == "current" else PANDA_LIMITS.q_mid
    rng = np.random.default_rng(seed)
    lo, hi = PANDA_LIMITS.q_min + margin, PANDA_LIMITS.q_max - margin
    starts = [q_cur, PANDA_LIMITS.q_mid] + [rng.uniform(lo, hi) for _ in range(random_seeds)]
    weights = 1.0 / (PANDA_LIMITS.q_max - PANDA_LIMITS.q_min)
    best: tuple[float, PoseSolution] | None = None
    fallback: PoseSolution | None = None
    count = 0
    for start in starts:
        got = solve_pose(
            model,
            position,
            rotation,
            start,
            q_pref,
            iterations=iterations,
            damping=damping,
            k_null=k_null,
            margin=margin,
            tolerance=tolerance,
        )
        cost = float(np.linalg.norm((got.q - q_pref) * weights))
        if got.converged:
            count += 1
            if best is None or cost < best[0]:
                best = (cost, got)
        elif fallback is None or got.position_error + got.orientation_error < (
            fallback.position_error + fallback.orientation_error
        ):
            fallback = got
    if best is not None:
        return best[1]._replace(candidates=count)
    assert fallback is not None
    return fallback._replace(candidates=0)
