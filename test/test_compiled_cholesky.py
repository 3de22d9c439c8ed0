"""The kernels' Cholesky solve against numpy, and its refusal of an indefinite matrix."""

from __future__ import annotations

import numpy as np

from pandahrc.compiled.cholesky import cholesky_solve


def test_solves_spd_systems_like_numpy():
    rng = np.random.default_rng(0)
    for n in (1, 3, 6, 7):
        B = rng.normal(size=(n, n))
        A = B @ B.T + n * np.eye(n)
        b = rng.normal(size=n)
        x = np.empty(n)
        assert cholesky_solve(A, b, x)
        np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-12, atol=1e-12)


def test_indefinite_matrix_is_refused_and_x_untouched():
    A = np.diag([1.0, -1.0, 2.0])
    x = np.full(3, 7.0)
    assert not cholesky_solve(A, np.ones(3), x)
    np.testing.assert_array_equal(x, np.full(3, 7.0))
