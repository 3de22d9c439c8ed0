"""Compiled ``W = J_t M^-1 J_t^T`` for the 1 kHz MPVI step (see
:func:`pandahrc.mpvi.impedance_model.translational_mobility`, which calls it)."""

from __future__ import annotations

import numba
import numpy as np

from pandahrc.compiled.cholesky import cholesky_solve
from pandahrc.compiled.types import BOOL, IN2, OUT2


@numba.njit(BOOL(IN2, IN2, OUT2), cache=True)
def translational_mobility_kernel(M: np.ndarray, J: np.ndarray, W: np.ndarray) -> bool:
    """Fill ``W`` (3, 3) [1/kg] with ``J_t M^-1 J_t^T`` (``J_t`` = the first three rows of ``J``);
    ``False`` (``W`` incomplete) when ``M`` is not numerically positive definite."""
    n = M.shape[0]
    x = np.empty(n)
    for a in range(3):
        if not cholesky_solve(M, J[a], x):  # x = M^-1 J_t[a]^T
            return False
        for b in range(3):
            s = 0.0
            for k in range(n):
                s += J[b, k] * x[k]
            W[b, a] = s
    return True
