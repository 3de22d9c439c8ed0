"""The compiled kernels' linear solve is numpy's ``np.linalg.solve``, bit for bit, on every CPU."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from pandahrc.compiled.solve import NUMPY_GESV, solve_like_numpy

# numpy imported before pandahrc: OpenBLAS keeps the kernels it chose for this CPU (SkylakeX's
# on an Intel AVX-512 CPU, where scipy's build, numba's own solve, rounds differently)
_NATIVE_KERNELS = """
import numpy as np
from pandahrc.compiled.solve import NUMPY_GESV, solve_like_numpy
rng = np.random.default_rng(5)
differ = 0
for _ in range(2000):
    J = rng.normal(size=(6, 7))
    A = J @ J.T + rng.choice([0.04, 1e-4]) * np.eye(6)
    b = rng.normal(size=6)
    differ += solve_like_numpy(A, b).tobytes() != np.linalg.solve(A, b).tobytes()
print(NUMPY_GESV, differ)
"""


def test_numpys_own_lapack_is_found_in_this_environment():
    assert NUMPY_GESV


def test_the_solve_is_numpys_to_the_bit_with_the_kernels_openblas_chose_for_this_cpu():
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
    out = subprocess.run(
        [sys.executable, "-c", _NATIVE_KERNELS], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "0"]


def test_random_and_ill_conditioned_systems_give_numpys_bits():
    rng = np.random.default_rng(3)
    for n in (1, 2, 6, 7):
        for scale in (1.0, 1e-8, 1e8):
            A = rng.normal(size=(n, n)) * scale
            A[0] *= 1e-6  # a badly scaled row: partial pivoting must choose as numpy does
            b = rng.normal(size=n)
            assert solve_like_numpy(A, b).tobytes() == np.linalg.solve(A, b).tobytes()


def test_inputs_are_not_modified_and_any_layout_is_accepted():
    rng = np.random.default_rng(4)
    A = np.asfortranarray(rng.normal(size=(6, 6)) + 6 * np.eye(6))
    b = rng.normal(size=6)
    A0, b0 = A.copy(), b.copy()
    x = solve_like_numpy(A, b)
    assert np.array_equal(A, A0) and np.array_equal(b, b0)
    assert x.tobytes() == np.linalg.solve(A, b).tobytes()
    strided = np.ascontiguousarray(np.repeat(A, 2, axis=1))[:, ::2]
    assert solve_like_numpy(strided, b).tobytes() == x.tobytes()


def test_a_non_finite_system_gives_all_nan():
    A = np.eye(3)
    A[1, 2] = np.nan
    assert np.isnan(solve_like_numpy(A, np.ones(3))).all()
    assert np.isnan(solve_like_numpy(np.eye(3), np.array([1.0, np.inf, 0.0]))).all()


def test_a_singular_system_raises_numpys_error():
    with pytest.raises(np.linalg.LinAlgError, match="Singular matrix"):
        solve_like_numpy(np.zeros((4, 4)), np.ones(4))
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.solve(np.zeros((4, 4)), np.ones(4))
