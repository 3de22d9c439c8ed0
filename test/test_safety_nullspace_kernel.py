"""The compiled null-space terms against the signed-minors definition (Eqs. 5-6) and a LAPACK
Cholesky solve; sign continuity; the singular-Jacobian and non-positive-inertia refusals."""

from __future__ import annotations

import numpy as np
from scipy.linalg import cho_factor, cho_solve

from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import Q_READY
from pandahrc.safety.nullspace_coordinates import nullspace_terms
from pandahrc.safety.nullspace_kernel import (
    INERTIA_NOT_POSITIVE_DEFINITE,
    SINGULAR_JACOBIAN,
    nullspace_drive,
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
