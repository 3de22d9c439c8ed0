"""Compiled null-space terms and free joint acceleration for the null-space filter (Paper V Eqs. 5-6).

One numba-compiled call replaces :func:`pandahrc.safety.nullspace_coordinates.nullspace_terms_fast`
(two LAPACK calls for the QR of ``J^T``) plus the Cholesky solve and the filling of the kernel's
``X`` matrix (:mod:`pandahrc.safety.barrier_kernel`) in :meth:`NullspaceSafetyFilter.compute`:

- ``Z``: Householder QR of ``J^T`` (7 x 6), ``J^T = Q R``; the last column ``q_7`` of ``Q`` spans
  ``null(J)`` (Eq. 5); with ``det Q = (-1)^6 = 1`` (six reflectors, each of determinant -1),
  ``det [J^T, q_7] = prod(diag R)``, so ``Z = sign(prod diag R) q_7`` has the sign convention of
  the signed-minors vector of :func:`~pandahrc.safety.nullspace_coordinates.nullspace_vector`
  (``det [J^T, Z] > 0``); then ``Z`` is flipped to keep ``Z . Z_previous >= 0``;
- ``M_N = Z M Z^T``, ``N = Z M / M_N`` (Eq. 6, ``W = M``), ``v_N = N dq``, ``Z dq_err``;
- ``ddq_free = M^-1 (tau_nom + tau_ext - C dq)`` by a Cholesky factorisation of ``M``;
- ``X = [[dq, ddq_free, Z^T / M_N, 0], [0, 0, 0, dq]]`` (``M^-1 N^T = Z^T / M_N``).

The singular-Jacobian test is :func:`nullspace_vector`'s: ``|prod(diag R)| < 1e-12``.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import types

from pandahrc.compiled.cholesky import cholesky_solve
from pandahrc.compiled.types import BOOL, F8, I8, IN1, IN2, OUT1, OUT2

#: status codes returned in place of M_N (negative)
SINGULAR_JACOBIAN = -1.0
INERTIA_NOT_POSITIVE_DEFINITE = -2.0


@numba.njit(types.UniTuple(F8, 3)(IN2, IN2, IN1, IN1, IN1, IN1, BOOL, OUT1, OUT1, OUT2), cache=True)
def nullspace_drive(
    J: np.ndarray,
    M: np.ndarray,
    dq: np.ndarray,
    dq_err: np.ndarray,
    drive: np.ndarray,
    previous: np.ndarray,
    has_previous: bool,
    Z: np.ndarray,
    N: np.ndarray,
    X: np.ndarray,
) -> tuple[float, float, float]:
    """Fill ``Z``, ``N`` (7,) and ``X`` (14, 4); return ``(M_N, v_N, Z dq_err)``.

    ``drive = tau_nom + tau_ext - C dq`` [Nm]. On failure ``M_N`` is :data:`SINGULAR_JACOBIAN`
    or :data:`INERTIA_NOT_POSITIVE_DEFINITE` and the outputs are not to be used.
    """
    n, m = 7, 6
    A = np.empty((n, m))  # J^T, overwritten by the reflectors
    for i in range(n):
        for j in range(m):
            A[i, j] = J[j, i]
    V = np.zeros((n, m))  # unit Householder vectors
    det = 1.0
    for j in range(m):
        norm = 0.0
        for i in range(j, n):
            norm += A[i, j] * A[i, j]
        norm = math.sqrt(norm)
        alpha = -norm if A[j, j] >= 0.0 else norm  # R_jj = alpha, no cancellation in v
        vnorm = 0.0
        for i in range(j, n):
            V[i, j] = A[i, j]
        V[j, j] -= alpha
        for i in range(j, n):
            vnorm += V[i, j] * V[i, j]
        vnorm = math.sqrt(vnorm)
        if vnorm > 0.0:
            for i in range(j, n):
                V[i, j] /= vnorm
        else:  # column already zero below the diagonal with R_jj = 0: a singular Jacobian
            det = 0.0
        for k in range(j, m):  # A <- (I - 2 v v^T) A
            s = 0.0
            for i in range(j, n):
                s += V[i, j] * A[i, k]
            for i in range(j, n):
                A[i, k] -= 2.0 * s * V[i, j]
        det *= A[j, j]
    if abs(det) < 1e-12:
        return SINGULAR_JACOBIAN, 0.0, 0.0
    # q_7 = H_1 ... H_6 e_7
    for i in range(n):
        Z[i] = 0.0
    Z[n - 1] = 1.0
    for j in range(m - 1, -1, -1):
        s = 0.0
        for i in range(j, n):
            s += V[i, j] * Z[i]
        for i in range(j, n):
            Z[i] -= 2.0 * s * V[i, j]
    flip = det < 0.0
    if has_previous:
        dot = 0.0
        for i in range(n):
            dot += (-Z[i] if flip else Z[i]) * previous[i]
        if dot < 0.0:
            flip = not flip
    if flip:
        for i in range(n):
            Z[i] = -Z[i]
    # M_N, N, v_N, Z dq_err
    inertia = 0.0
    for i in range(n):
        s = 0.0
        for k in range(n):
            s += M[i, k] * Z[k]
        N[i] = s
        inertia += s * Z[i]
    v_n = 0.0
    z_err = 0.0
    for i in range(n):
        N[i] /= inertia
        v_n += N[i] * dq[i]
        z_err += Z[i] * dq_err[i]
    # ddq_free = M^-1 drive (Cholesky)
    if not cholesky_solve(M, drive, X[:n, 1]):
        return INERTIA_NOT_POSITIVE_DEFINITE, 0.0, 0.0
    for i in range(n):
        X[i, 0] = dq[i]
        X[i, 2] = Z[i] / inertia
        X[n + i, 3] = dq[i]
    return inertia, v_n, z_err


@numba.njit(types.Tuple((I8, F8))(IN1, IN1, F8, F8, F8, F8, F8, F8, F8, F8, F8, F8, OUT2, OUT1), cache=True)
def merged_rows(
    coef: np.ndarray,
    b: np.ndarray,
    w0: float,
    w1: float,
    wn: float,
    tank_a0: float,
    tank_a1: float,
    tank_n: float,
    b_T: float,
    k_gap: float,
    d_gap: float,
    zero_row: float,
    C: np.ndarray,
    u: np.ndarray,
) -> tuple[int, float]:
    """The merged rows of :meth:`NullspaceSafetyFilter._solve_reduced` into ``C`` (5, 2) and
    ``u`` (5,): ``(m, stuck)``, the row count and the largest violation of a row no ``z`` can
    change (``-inf`` when none). ``coef`` and ``b`` are the barrier rows' ``c_i`` and ``b_i``;
    ``wn = |w|`` and ``tank_n = |[a_0, a_1]|`` come from the caller (Python's ``math.hypot``);
    ``k_gap = k_n - min_gain``, ``d_gap = d_n - min_gain``."""
    upper = math.inf
    lower = math.inf
    stuck = -math.inf
    for i in range(coef.shape[0]):
        ci, bi = coef[i], b[i]
        scale = abs(ci) * wn
        if scale <= zero_row:
            stuck = max(stuck, -bi)
        elif ci > 0.0:
            upper = min(upper, bi / scale)
        else:
            lower = min(lower, bi / scale)
    if tank_n <= zero_row:
        stuck = max(stuck, -b_T)
    m = 0
    if upper < math.inf:
        C[m, 0], C[m, 1], u[m] = w0 / wn, w1 / wn, upper
        m += 1
    if lower < math.inf:
        C[m, 0], C[m, 1], u[m] = -w0 / wn, -w1 / wn, lower
        m += 1
    if tank_n > zero_row:
        C[m, 0], C[m, 1], u[m] = tank_a0 / tank_n, tank_a1 / tank_n, b_T / tank_n
        m += 1
    C[m, 0], C[m, 1], u[m] = -1.0, 0.0, k_gap
    C[m + 1, 0], C[m + 1, 1], u[m + 1] = 0.0, -1.0, d_gap
    return m + 2, stuck


@numba.njit(F8(IN1, IN1, F8, F8, F8, F8, F8, F8, F8, F8, F8), cache=True)
def original_violation(
    coef: np.ndarray,
    b: np.ndarray,
    w0: float,
    w1: float,
    z0: float,
    z1: float,
    tank_a0: float,
    tank_a1: float,
    b_T: float,
    k_gap: float,
    d_gap: float,
) -> float:
    """The largest violation of ``z`` on the unmerged rows: every barrier row ``c_i w^T z <= b_i``,
    the tank row and both positivity rows."""
    wz = w0 * z0 + w1 * z1
    worst = -math.inf
    for i in range(coef.shape[0]):
        worst = max(worst, coef[i] * wz - b[i])
    return max(worst, tank_a0 * z0 + tank_a1 * z1 - b_T, -z0 - k_gap, -z1 - d_gap)
