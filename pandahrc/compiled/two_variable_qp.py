"""The exact minimiser of a strictly convex QP in two variables, by enumerating its active sets.

``min 1/2 x^T H x + g^T x  s.t.  C x <= u`` with ``H`` (2 x 2) symmetric positive definite and
``k`` rows. The minimiser is unique and satisfies the KKT conditions with some active set ``A``
of at most two linearly independent rows (more active rows at a vertex are dependent on two of
them in the plane)::

    H x + g + C_A^T lam = 0,   C_A x = u_A,   lam >= 0,   C x <= u

so it is one of ``1 + k + k (k - 1) / 2`` candidates: the unconstrained minimiser
``x_0 = -H^-1 g``; per row ``i`` violated at ``x_0``, the minimiser on its line,
``x = x_0 - lam H^-1 c_i`` with ``lam = (c_i x_0 - u_i) / (c_i H^-1 c_i) > 0``; per pair of
independent rows, their intersection with its multipliers from ``[c_i, c_j] lam = -(H x + g)``.
A candidate is accepted when its multipliers are ``>= -dual_tol`` and every row holds within
``primal_tol``; of the accepted ones (they are the same point up to rounding, or none when the
rows admit no ``x``) the one of least cost is returned. No iteration, no warm start: every call
costs the same few hundred floating-point operations.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import types

from pandahrc.compiled.types import F8, I8, IN1, IN2, OUT1

SOLVED = 0
INFEASIBLE = 1
NOT_FINITE = 2

_INDEPENDENT = 1e-12  # |det [c_i; c_j]| / (|c_i| |c_j|) below this: parallel rows, no vertex


@numba.njit(cache=True)
def _violation(C: np.ndarray, u: np.ndarray, x0: float, x1: float) -> float:
    """``max(C x - u)`` (``-inf`` without rows)."""
    worst = -math.inf
    for r in range(C.shape[0]):
        worst = max(worst, C[r, 0] * x0 + C[r, 1] * x1 - u[r])
    return worst


@numba.njit(cache=True)
def _holds(C: np.ndarray, u: np.ndarray, x0: float, x1: float, i: int, j: int, tol: float) -> bool:
    """Every row but ``i`` and ``j`` (the active ones; -1 for none) holds at ``x`` within ``tol``."""
    for r in range(C.shape[0]):
        if r != i and r != j and C[r, 0] * x0 + C[r, 1] * x1 - u[r] > tol:
            return False
    return True


@numba.njit(types.Tuple((I8, I8, F8))(IN2, IN1, IN2, IN1, F8, F8, OUT1), cache=True)
def solve_two_variable_qp(
    H: np.ndarray,
    g: np.ndarray,
    C: np.ndarray,
    u: np.ndarray,
    primal_tol: float,
    dual_tol: float,
    x: np.ndarray,
) -> tuple[int, int, float]:
    """Write the minimiser into ``x``; ``(SOLVED, active rows, max(C x - u))``, or
    ``(INFEASIBLE, 0, inf)`` and ``(NOT_FINITE, 0, inf)`` (a NaN or inf in ``g``, ``C`` or ``u``)
    with ``x`` zero. ``H`` must be symmetric positive definite (the caller's check)."""
    k = C.shape[0]
    x[0], x[1] = 0.0, 0.0
    if not (np.isfinite(C).all() and np.isfinite(u).all() and np.isfinite(g).all()):
        return NOT_FINITE, 0, math.inf
    h00, h01, h11 = H[0, 0], H[0, 1], H[1, 1]
    det_h = h00 * h11 - h01 * h01
    i00, i01, i11 = h11 / det_h, -h01 / det_h, h00 / det_h  # H^-1
    x0 = -(i00 * g[0] + i01 * g[1])
    x1 = -(i01 * g[0] + i11 * g[1])
    best = math.inf
    best0 = best1 = 0.0
    best_active = -1
    # the unconstrained minimiser
    if _holds(C, u, x0, x1, -1, -1, primal_tol):
        x[0], x[1] = x0, x1
        return SOLVED, 0, _violation(C, u, x0, x1)
    # one active row
    for i in range(k):
        c0, c1 = C[i, 0], C[i, 1]
        w0, w1 = i00 * c0 + i01 * c1, i01 * c0 + i11 * c1  # H^-1 c_i
        s = c0 * w0 + c1 * w1
        if not s > 0.0:
            continue
        lam = (c0 * x0 + c1 * x1 - u[i]) / s
        if lam < -dual_tol:
            continue
        y0, y1 = x0 - lam * w0, x1 - lam * w1
        if _holds(C, u, y0, y1, i, -1, primal_tol):
            cost = 0.5 * (h00 * y0 * y0 + 2.0 * h01 * y0 * y1 + h11 * y1 * y1) + g[0] * y0 + g[1] * y1
            if cost < best:
                best, best0, best1, best_active = cost, y0, y1, 1
    # two active rows: their intersection
    for i in range(k):
        a0, a1 = C[i, 0], C[i, 1]
        for j in range(i + 1, k):
            b0, b1 = C[j, 0], C[j, 1]
            det = a0 * b1 - a1 * b0
            if abs(det) <= _INDEPENDENT * math.hypot(a0, a1) * math.hypot(b0, b1):
                continue
            y0 = (u[i] * b1 - a1 * u[j]) / det
            y1 = (a0 * u[j] - u[i] * b0) / det
            # [c_i, c_j] lam = -(H y + g): the transpose of the system above
            r0 = -(h00 * y0 + h01 * y1 + g[0])
            r1 = -(h01 * y0 + h11 * y1 + g[1])
            lam_i = (r0 * b1 - b0 * r1) / det
            lam_j = (a0 * r1 - r0 * a1) / det
            if lam_i < -dual_tol or lam_j < -dual_tol:
                continue
            if _holds(C, u, y0, y1, i, j, primal_tol):
                cost = 0.5 * (h00 * y0 * y0 + 2.0 * h01 * y0 * y1 + h11 * y1 * y1) + g[0] * y0 + g[1] * y1
                if cost < best:
                    best, best0, best1, best_active = cost, y0, y1, 2
    if best_active < 0:
        return INFEASIBLE, 0, math.inf
    x[0], x[1] = best0, best1
    return SOLVED, best_active, _violation(C, u, best0, best1)
