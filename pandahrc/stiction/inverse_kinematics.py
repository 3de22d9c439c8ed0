"""Goal configuration from an EE pose (Paper I Eq. 1, ``q = K^-1(xi)``), choosing among redundant solutions.

Damped least squares with a null-space preference (Siciliano & Khatib):

    e   = [p_d - p(q);  log(R_d R(q)^T)]                      pose error, base frame [m; rad]
    dq  = J^T (J J^T + lambda^2 I)^-1 e + k_n N (q_pref - q)   N = I - J^+ J
    q  <- clip(q + dq, q_min + margin, q_max - margin)

The 7-DOF Panda has a one-parameter family of solutions; the null-space term picks the one
closest to ``q_pref`` (the current configuration by default, so the robot does not swing its
elbow; ``prefer="mid"`` picks the joint mid-range instead). Several seeds are tried (current,
mid-range, seeded random); among the converged solutions the one with the least weighted
distance to ``q_pref`` wins.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from pandahrc.control.orientation import matrix_from_quat
from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import PANDA_LIMITS


class IkResult(NamedTuple):
    q: np.ndarray  # (7,) solution [rad]
    position_error: float  # |p_d - p(q)| [m]
    orientation_error: float  # |log(R_d R^T)| [rad]
    converged: bool
    candidates: int  # converged candidates compared


def _solve_from(
    model: RobotModel,
    seed: np.ndarray,
    p_d: np.ndarray,
    R_d: np.ndarray,
    q_pref: np.ndarray,
    iterations: int,
    damping: float,
    k_null: float,
    margin: float,
) -> tuple[np.ndarray, float, float]:
    lo, hi = PANDA_LIMITS.q_min + margin, PANDA_LIMITS.q_max - margin
    q = np.clip(seed.astype(float), lo, hi)
    ep = er = np.inf
    for _ in range(iterations):
        p, R = model.ee_pose(q)
        e = np.concatenate([p_d - p, pin.log3(R_d @ R.T)])
        ep, er = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
        if ep < 1e-6 and er < 1e-5:
            break
        J = model.jacobian(q)
        step = J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(6), e)
        N = np.eye(7) - np.linalg.pinv(J) @ J
        q = np.clip(q + step + k_null * N @ (q_pref - q), lo, hi)
    return q, ep, er


def solve_ik(
    model: RobotModel,
    position: np.ndarray,
    quaternion_xyzw: np.ndarray,
    q_current: np.ndarray,
    prefer: str = "current",
    seed: int = 0,
    random_seeds: int = 4,
    iterations: int = 300,
    damping: float = 0.05,
    k_null: float = 0.05,
    margin: float = 0.1,
    tolerance: tuple[float, float] = (1e-4, 1e-3),
) -> IkResult:
    """A joint goal for the EE pose (position [m], quaternion ``[x, y, z, w]``), or ``converged=False``."""
    if prefer not in ("current", "mid"):
        raise ValueError("prefer must be 'current' or 'mid'")
    p_d = np.asarray(position, dtype=float)
    R_d = matrix_from_quat(np.asarray(quaternion_xyzw, dtype=float))
    q_cur = np.asarray(q_current, dtype=float)
    q_pref = q_cur if prefer == "current" else PANDA_LIMITS.q_mid
    rng = np.random.default_rng(seed)
    lo, hi = PANDA_LIMITS.q_min + margin, PANDA_LIMITS.q_max - margin
    seeds = [q_cur, PANDA_LIMITS.q_mid] + [rng.uniform(lo, hi) for _ in range(random_seeds)]
    weights = 1.0 / (PANDA_LIMITS.q_max - PANDA_LIMITS.q_min)
    best: tuple[float, np.ndarray, float, float] | None = None
    fallback: tuple[float, np.ndarray, float, float] | None = None
    count = 0
    for s in seeds:
        q, ep, er = _solve_from(model, s, p_d, R_d, q_pref, iterations, damping, k_null, margin)
        cost = float(np.linalg.norm((q - q_pref) * weights))
        if ep <= tolerance[0] and er <= tolerance[1]:
            count += 1
            if best is None or cost < best[0]:
                best = (cost, q, ep, er)
        elif fallback is None or ep + er < fallback[2] + fallback[3]:
            fallback = (cost, q, ep, er)
    if best is not None:
        return IkResult(best[1], best[2], best[3], True, count)
    assert fallback is not None
    return IkResult(fallback[1], fallback[2], fallback[3], False, 0)
