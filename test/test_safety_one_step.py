"""Paper IV's 1-step filter's projection: Hildreth's method, stopped at its fixed point."""

from __future__ import annotations

import numpy as np

from pandahrc.safety.one_step import project_halfspaces


def _hildreth_all_sweeps(k: np.ndarray, A: np.ndarray, b: np.ndarray, iterations: int = 100) -> np.ndarray:
    """Every sweep, none skipped (the reference the early stop must equal bit for bit)."""
    lam = np.zeros(A.shape[0])
    norms = np.einsum("ij,ij->i", A, A)
    u = k.copy()
    for _ in range(iterations):
        for i in range(A.shape[0]):
            step = (float(A[i] @ u) - float(b[i])) / norms[i]
            new = max(0.0, lam[i] + step)
            u -= (new - lam[i]) * A[i]
            lam[i] = new
    return u


def test_the_early_stop_gives_every_sweeps_result_bit_for_bit() -> None:
    rng = np.random.default_rng(3)
    active = 0
    for _ in range(300):
        m = int(rng.integers(2, 7))
        A = rng.standard_normal((m, 3))
        k = rng.standard_normal(3) * 10.0
        b = A @ k + rng.standard_normal(m) * 5.0  # some rows violated by k, some not
        got = project_halfspaces(k, A, b)
        assert got.tobytes() == _hildreth_all_sweeps(k, A, b).tobytes()
        active += bool(np.any(A @ k > b))
    assert 50 < active < 300  # both kinds of problem were drawn


def test_no_violated_row_returns_the_nominal_after_one_sweep() -> None:
    A = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    k = np.array([0.5, -0.25, 3.0])
    out = project_halfspaces(k, A, np.array([1.0, 1.0]))
    assert out.tobytes() == k.tobytes() and out is not k
