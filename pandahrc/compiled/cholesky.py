"""Cholesky solve of a small symmetric positive definite system, inside compiled kernels."""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def cholesky_solve(A: np.ndarray, b: np.ndarray, x: np.ndarray) -> bool:
    """``x = A^-1 b`` by ``A = L L^T`` (lower triangle of ``A`` read); ``False`` if ``A`` is not
    numerically positive definite (``x`` then not written)."""
    n = A.shape[0]
    L = np.zeros((n, n))
    for i in range(n):
        for k in range(i + 1):
            s = A[i, k]
            for p in range(k):
                s -= L[i, p] * L[k, p]
            if i == k:
                if s <= 0.0:
                    return False
                L[i, i] = math.sqrt(s)
            else:
                L[i, k] = s / L[k, k]
    y = np.empty(n)
    for i in range(n):
        s = b[i]
        for p in range(i):
            s -= L[i, p] * y[p]
        y[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for p in range(i + 1, n):
            s -= L[p, i] * x[p]
        x[i] = s / L[i, i]
    return True
