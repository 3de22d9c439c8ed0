"""Minimum-jerk point-to-point motion (Flash & Hogan 1985), the hand path of a reaching person."""

from __future__ import annotations

import numpy as np


def minimum_jerk(
    start: np.ndarray, goal: np.ndarray, duration: float, t: float
) -> tuple[np.ndarray, np.ndarray]:
    """Position, velocity at ``t`` s after start: ``x0 + (x1 - x0)(10 s^3 - 15 s^4 + 6 s^5)``, ``s = t/T``."""
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    if duration <= 0.0:
        return (goal.copy() if t >= 0.0 else start.copy()), np.zeros_like(start)
    s = min(max(t / duration, 0.0), 1.0)
    shape = s**3 * (10.0 - 15.0 * s + 6.0 * s * s)
    rate = (30.0 * s * s - 60.0 * s**3 + 30.0 * s**4) / duration if 0.0 < s < 1.0 else 0.0
    delta = goal - start
    return start + shape * delta, rate * delta
