"""The compiled null-space terms against the signed-minors definition (Eqs. 5-6) and a LAPACK
Cholesky solve; sign continuity; the singular-Jacobian and non-positive-inertia refusals; the
compiled merging of Eq. 45's rows and its violation check against their definition in numpy."""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import Q_READY
from pandahrc.safety.nullspace_coordinates import nullspace_terms
from pandahrc.safety.nullspace_kernel import (
    INERTIA_NOT_POSITIVE_DEFINITE,
    SINGULAR_JACOBIAN,
    merged_rows,
    nullspace_drive,
    original_violation,
)

MODEL = RobotModel()


def _run(J, M, dq, dq_err, drive, previous=None):
    Z, N, X = np.empty(7), np.empty(7), np.zeros((14, 4))
    prev = Z if previous is None else previous
    inertia, v_n, z_err = nullspace_drive(J, M, dq, dq_err, drive, prev, previous is not None, Z, N, X)
    return inertia, v_n, z_err, Z, N, X


def test_matches_minors_definition_and_cholesky_solve():
    rng = np.random.default_rng(1)
    for _ in range(50):
        q = Q_READY + rng.normal(0.0, 0.5, 7)
        dq, dq_err, drive = rng.normal(0, 1, 7), rng.normal(0, 0.3, 7), rng.normal(0, 5, 7)
        dyn = MODEL.compute(q, dq)
        want = nullspace_terms(dyn.J, dyn.M, dq)  # signed minors: det [J^T, Z] > 0
        inertia, v_n, z_err, Z, N, X = _run(dyn.J, dyn.M, dq, dq_err, drive)
        np.testing.assert_allclose(Z, want.Z, atol=1e-12)
        np.testing.assert_allclose(dyn.J @ Z, 0.0, atol=1e-12)
        np.testing.assert_allclose(inertia, want.inertia, rtol=1e-12)
        np.testing.assert_allclose(N, want.N, atol=1e-11)
        np.testing.assert_allclose(v_n, want.velocity, atol=1e-11)
        np.testing.assert_allclose(z_err, want.Z @ dq_err, atol=1e-12)
        np.testing.assert_allclose(X[:7, 1], cho_solve(cho_factor(dyn.M), drive), rtol=1e-10, atol=1e-10)
        np.testing.assert_array_equal(X[:7, 0], dq)
        np.testing.assert_array_equal(X[7:, 3], dq)
        np.testing.assert_allclose(X[:7, 2], Z / inertia, atol=1e-14)
        assert not X[7:, :3].any() and not X[:7, 3].any()


def test_sign_follows_the_previous_vector():
    dyn = MODEL.compute(Q_READY, np.zeros(7))
    z = np.zeros(7)
    _, _, _, Z, _, _ = _run(dyn.J, dyn.M, z, z, z)
    _, _, _, Z_flipped, _, _ = _run(dyn.J, dyn.M, z, z, z, previous=-Z)
    np.testing.assert_allclose(Z_flipped, -Z, atol=1e-15)
    _, _, _, Z_kept, _, _ = _run(dyn.J, dyn.M, z, z, z, previous=Z)
    np.testing.assert_allclose(Z_kept, Z, atol=1e-15)


def test_singular_jacobian_and_indefinite_inertia_are_reported():
    dyn = MODEL.compute(Q_READY, np.zeros(7))
    z = np.zeros(7)
    J = dyn.J.copy()
    J[5] = J[4]  # rank 5: a two-dimensional null space
    assert _run(J, dyn.M, z, z, z)[0] == SINGULAR_JACOBIAN
    M = dyn.M.copy()
    M[6, 6] = -1.0
    assert _run(dyn.J, M, z, z, z)[0] == INERTIA_NOT_POSITIVE_DEFINITE


def _merged_by_numpy(coef, b, w0, w1, wn, tank_a0, tank_a1, tank_n, b_T, k_gap, d_gap, zero_row):
    """The merged rows of Eq. 45's QP from their definition, as whole-array numpy: the rows no z
    can change (violation ``-b_i``), the tightest bound of each sign of ``c_i`` along
    ``w / |w|``, the unit tank row and the two positivity rows. Divisions and minima are exact in
    IEEE arithmetic, so the kernel must give these values bit for bit."""
    scale = np.abs(coef) * wn
    free = scale <= zero_row
    up, down = ~free & (coef > 0.0), ~free & ~(coef > 0.0)
    stuck = float(np.max(-b[free], initial=-math.inf))
    if tank_n <= zero_row:
        stuck = max(stuck, -b_T)
    rows = []
    if up.any():
        rows.append((w0 / wn, w1 / wn, float(np.min(b[up] / scale[up]))))
    if down.any():
        rows.append((-w0 / wn, -w1 / wn, float(np.min(b[down] / scale[down]))))
    if tank_n > zero_row:
        rows.append((tank_a0 / tank_n, tank_a1 / tank_n, b_T / tank_n))
    rows += [(-1.0, 0.0, k_gap), (0.0, -1.0, d_gap)]
    return [[r[0], r[1]] for r in rows], [r[2] for r in rows], stuck


def test_row_merging_and_the_violation_check_match_their_definition_bit_for_bit():
    rng = np.random.default_rng(11)
    for trial in range(400):
        k = int(rng.integers(0, 8))
        coef = rng.normal(size=k) * rng.choice([1e-14, 1e-3, 1.0, 10.0], size=k)
        b = rng.normal(size=k)
        w0, w1 = (rng.normal(size=2) * rng.choice([1e-14, 1.0])).tolist()
        tank_a0, tank_a1 = (rng.normal(size=2) * rng.choice([0.0, 1.0])).tolist()
        b_T, k_gap, d_gap = rng.normal(size=3).tolist()
        wn, tank_n = math.hypot(w0, w1), math.hypot(tank_a0, tank_a1)
        args = (w0, w1, wn, tank_a0, tank_a1, tank_n, b_T, k_gap, d_gap, 1e-12)
        C, u = np.full((5, 2), np.nan), np.full(5, np.nan)
        m, stuck = merged_rows(coef, b, *args, C, u)
        C_np, u_np, stuck_np = _merged_by_numpy(coef, b, *args)
        assert m == len(u_np) and stuck == stuck_np, trial
        assert C[:m].tolist() == C_np and u[:m].tolist() == u_np, trial
        z0, z1 = rng.normal(size=2).tolist()
        wz = w0 * z0 + w1 * z1
        rows = np.concatenate([coef * wz - b, [tank_a0 * z0 + tank_a1 * z1 - b_T, -z0 - k_gap, -z1 - d_gap]])
        expected = float(rows.max())
        got = original_violation(coef, b, w0, w1, z0, z1, tank_a0, tank_a1, b_T, k_gap, d_gap)
        assert got == expected, trial
