"""The two-variable QP in closed form: quadprog's minimiser on random problems (general ``H``
and ``g``), the infeasible ones refused, degenerate rows (parallel, duplicated, three through
one vertex, zero), no rows, and non-finite input."""

from __future__ import annotations

import math

import numpy as np
import pytest
import quadprog

from pandahrc.compiled.two_variable_qp import INFEASIBLE, NOT_FINITE, SOLVED, solve_two_variable_qp

EPS = 1e-9


def _solve(H, g, C, u):
    x = np.empty(2)
    flag, active, violation = solve_two_variable_qp(
        np.asarray(H, float),
        np.asarray(g, float),
        np.asarray(C, float).reshape(-1, 2),
        np.asarray(u, float),
        EPS,
        EPS,
        x,
    )
    return flag, active, violation, x


def _quadprog(H, g, C, u):
    try:
        return quadprog.solve_qp(
            np.asarray(H, float), -np.asarray(g, float), -np.asarray(C, float).T, -np.asarray(u, float)
        )[0]
    except ValueError:
        return None


def test_random_problems_match_quadprog():
    rng = np.random.default_rng(7)
    solved = infeasible = 0
    for _ in range(2000):
        A = rng.normal(size=(2, 2))
        H = A @ A.T + rng.uniform(0.05, 2.0) * np.eye(2)
        g = rng.normal(size=2) * rng.choice([0.0, 1.0])
        k = int(rng.integers(1, 7))
        C = rng.normal(size=(k, 2)) * rng.choice([1e-2, 1.0, 10.0], size=(k, 1))
        u = rng.normal(size=k)
        flag, active, violation, x = _solve(H, g, C, u)
        exact = _quadprog(H, g, C, u)
        if exact is None:
            assert flag == INFEASIBLE and violation == math.inf and not x.any()
            infeasible += 1
            continue
        assert flag == SOLVED and 0 <= active <= 2
        np.testing.assert_allclose(x, exact, rtol=0.0, atol=1e-9 * max(1.0, float(np.abs(exact).max())))
        # the kernel's own max(C x - u), as numpy computes it up to the rounding of the products
        rounding = 1e-15 * (1.0 + float(np.abs(C).sum(axis=1).max() * np.abs(x).max() + np.abs(u).max()))
        assert violation == pytest.approx(float((C @ x - u).max()), abs=rounding) and violation <= EPS
        solved += 1
    assert solved > 800 and infeasible > 200, (solved, infeasible)


def test_unconstrained_minimiser_when_it_is_feasible():
    H, g = np.diag([2.0, 4.0]), np.array([-2.0, 4.0])  # minimiser (1, -1)
    flag, active, violation, x = _solve(H, g, [[1.0, 0.0]], [5.0])
    assert (flag, active) == (SOLVED, 0) and x.tolist() == [1.0, -1.0] and violation == -4.0


def test_one_and_two_active_rows():
    H = np.eye(2)
    # z = 0 infeasible for x0 >= 1: the projection (1, 0)
    flag, active, _, x = _solve(H, [0.0, 0.0], [[-1.0, 0.0]], [-1.0])
    assert (flag, active) == (SOLVED, 1) and np.allclose(x, [1.0, 0.0], atol=1e-15)
    # x0 >= 1 and x1 >= 1: the vertex (1, 1)
    flag, active, _, x = _solve(H, [0.0, 0.0], [[-1.0, 0.0], [0.0, -1.0]], [-1.0, -1.0])
    assert (flag, active) == (SOLVED, 2) and np.allclose(x, [1.0, 1.0], atol=1e-15)


def test_degenerate_rows():
    H = np.diag([1.0, 9.0])
    # parallel and duplicated rows: the tighter one binds, no vertex is formed of them
    C = [[-1.0, 0.0], [-2.0, 0.0], [-1.0, 0.0]]
    flag, active, _, x = _solve(H, [0.0, 0.0], C, [-1.0, -3.0, -1.0])
    assert flag == SOLVED and active == 1 and np.allclose(x, [1.5, 0.0], atol=1e-15)
    # three rows through the vertex (1, 1), all active
    C = [[-1.0, 0.0], [0.0, -1.0], [-1.0, -1.0]]
    flag, active, _, x = _solve(H, [0.0, 0.0], C, [-1.0, -1.0, -2.0])
    assert flag == SOLVED and np.allclose(x, [1.0, 1.0], atol=1e-15)
    # a zero row: satisfied (0 <= 1) is no constraint, violated (0 <= -1) makes it infeasible
    assert _solve(H, [0.0, 0.0], [[0.0, 0.0], [-1.0, 0.0]], [1.0, -1.0])[0] == SOLVED
    assert _solve(H, [0.0, 0.0], [[0.0, 0.0]], [-1.0])[0] == INFEASIBLE
    # parallel rows with an empty strip between them
    assert _solve(H, [0.0, 0.0], [[1.0, 0.0], [-1.0, 0.0]], [-1.0, -1.0])[0] == INFEASIBLE


def test_no_rows_and_non_finite_input():
    flag, active, violation, x = _solve(np.eye(2), [1.0, -2.0], np.zeros((0, 2)), np.zeros(0))
    assert (flag, active, violation) == (SOLVED, 0, -math.inf) and x.tolist() == [-1.0, 2.0]
    for C, u, g in (
        ([[math.nan, 0.0]], [1.0], [0.0, 0.0]),
        ([[1.0, 0.0]], [math.inf], [0.0, 0.0]),
        ([[1.0, 0.0]], [1.0], [0.0, math.nan]),
    ):
        flag, _, violation, x = _solve(np.eye(2), g, C, u)
        assert flag == NOT_FINITE and violation == math.inf and not x.any()
