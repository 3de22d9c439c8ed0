"""Random instances of the null-space filter's merged QP (Paper V Eqs. 34, 41-45), shared by the
solver and reference tests."""

from __future__ import annotations

import numpy as np


def reduced_problem(
    rng: np.random.Generator, min_gain: float
) -> tuple[
    tuple[list[float], list[float], float, float, float, float, float, float, float], np.ndarray, np.ndarray
]:
    """``(args, C, u)``: the arguments of ``NullspaceSafetyFilter._solve_reduced`` (parallel
    barrier rows ``c_i w``, a tank row, positivity with ``min_gain``) and the same QP unmerged,
    ``C z <= u``."""
    w = rng.normal(size=2) * rng.choice([1e-3, 1.0, 30.0])
    k = int(rng.integers(1, 8))
    coef = (rng.normal(size=k) * rng.choice([1e-3, 1.0, 10.0])).tolist()
    b = rng.normal(0.0, 1.0, k).tolist()
    tank_a, b_T = rng.normal(size=2) * np.array([1.0, 1e-3]), float(rng.normal(1.0, 1.0))
    k_n, d_n = float(rng.uniform(1.0, 20.0)), float(rng.uniform(1.0, 10.0))
    C = np.vstack([np.outer(coef, w), tank_a, [-1.0, 0.0], [0.0, -1.0]])
    u = np.array(b + [b_T, k_n - min_gain, d_n - min_gain])
    return (coef, b, float(w[0]), float(w[1]), float(tank_a[0]), float(tank_a[1]), b_T, k_n, d_n), C, u
