"""Compiled per-cycle condensing of the MPVI QP (Paper VI Eqs. 47, 51-55, 58-59).

One numba-compiled call does what :meth:`pandahrc.mpvi.problem.MpviProblem.solve` did in ~25
small numpy calls before the solver (the numpy version stays in :mod:`pandahrc.mpvi.problem`,
``MpviProblem(..., compiled=False)``, as the tests' oracle):

1. ``X^r`` (Eq. 47): ``E = map [e_p, e_v, U^r, rho_d_1..h, rho_d_dot_1..h]`` with the cached map of
   :meth:`MpviProblem._build` (positions ``rho^r`` and the impedance variable ``rho^r + rho_dot^r / gamma``);
2. per obstacle and horizon step ``j`` the unit normal ``n_j`` of the ray from the obstacle to the
   linearization point and the bound ``b_j = n_j^T (w^r_j - c) - R`` (Eq. 36 at ``X^r``, Eqs. 58-59);
   with ``instant`` the current-state row's bound (module docstring of :mod:`pandahrc.mpvi.problem`);
3. only when some bound is negative (else ``U_tilde = 0`` is optimal and the QP is skipped): the
   rows ``-(n_j^T V)(P + V/gamma)_j`` per modal axis and the current-state row
   ``n_0^T V diag(lambda) / gamma``, each scaled to unit norm with its bound.

Returns the smallest unscaled bound (``>= 0``: skip the QP).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import types

from pandahrc.compiled.types import BOOL, F8, IN1, IN2, IN3, OUT1, OUT2, OUT3


@numba.njit(
    F8(
        IN2, OUT2, IN1, IN1, IN2, IN2, IN2, IN2, IN1, IN2, IN2, BOOL, IN3, IN2, IN2, IN2, IN2, IN1,
        F8, F8, BOOL, F8, OUT2, OUT3, OUT2, OUT2, OUT1,
    ),
    cache=True,
)  # fmt: skip
def condense(
    mp: np.ndarray,
    Zw: np.ndarray,
    rho: np.ndarray,
    rho_dot: np.ndarray,
    ref_p: np.ndarray,
    ref_v: np.ndarray,
    Ur: np.ndarray,
    centers: np.ndarray,
    radii: np.ndarray,
    center_velocities: np.ndarray,
    lin: np.ndarray,
    use_reference: bool,
    neg_St: np.ndarray,
    St2: np.ndarray,
    V: np.ndarray,
    VL: np.ndarray,
    W_gamma: np.ndarray,
    fref_gains: np.ndarray,
    gamma: float,
    g0: float,
    instant: bool,
    instant_margin: float,
    E: np.ndarray,
    normals: np.ndarray,
    instant_normals: np.ndarray,
    C: np.ndarray,
    upper: np.ndarray,
) -> float:
    """Fill ``E`` (2h, m), ``normals``, ``instant_normals``, ``upper`` and (when needed) ``C``.

    Shapes: ``mp`` (2 h m, (2 + 3 h) m), ``Zw`` ((2 + 3 h), m) work array, ``ref_p``/``ref_v``
    (h + 1, m), ``Ur`` (h, m), ``center_velocities`` (n_obs, m) (the current-state row's
    ``rho_dot`` is relative to each centre), ``lin`` (h, m) (ignored with ``use_reference``),
    ``neg_St`` (h, m, h),
    ``St2`` (h, m), ``C`` (n_obs rows_per_obstacle, m h), ``upper`` (n_obs rows_per_obstacle,).
    """
    h, m = Ur.shape
    n_obs = centers.shape[0]
    rows = h + (1 if instant else 0)
    for a in range(m):
        Zw[0, a] = ref_p[0, a] - rho[a]
        Zw[1, a] = ref_v[0, a] - rho_dot[a]
        for j in range(h):
            Zw[2 + j, a] = Ur[j, a]
            Zw[2 + h + j, a] = ref_p[1 + j, a]
            Zw[2 + 2 * h + j, a] = ref_v[1 + j, a]
    nzr = Zw.shape[0]
    for r in range(E.shape[0]):
        for a in range(m):
            row = r * m + a
            s = 0.0
            for k in range(nzr):
                for b2 in range(m):
                    s += mp[row, k * m + b2] * Zw[k, b2]
            E[r, a] = s
    min_upper = math.inf
    for o in range(n_obs):
        R = radii[o]
        lo = o * rows
        for j in range(h):
            d2 = 0.0
            for a in range(m):
                x = (E[j, a] if use_reference else lin[j, a]) - centers[o, a]
                normals[o, j, a] = x
                d2 += x * x
            dist = max(math.sqrt(d2), 1e-12)
            b = 0.0
            for a in range(m):
                normals[o, j, a] /= dist
                b += (E[h + j, a] - centers[o, a]) * normals[o, j, a]
            upper[lo + j] = b - R
            min_upper = min(min_upper, b - R)
        if instant:
            d2 = 0.0
            for a in range(m):
                d2 += (rho[a] - centers[o, a]) ** 2
            d0 = max(math.sqrt(d2), 1e-12)
            vn = 0.0
            for a in range(m):
                instant_normals[o, a] = (rho[a] - centers[o, a]) * (1.0 / d0)
                vn += instant_normals[o, a] * (rho_dot[a] - center_velocities[o, a])
            psi = d0 - R - instant_margin + vn / gamma
            drive = 0.0  # n0^T W (F_ref + u^r_0) / gamma
            for a in range(m):
                f = fref_gains[0] * Zw[0, a] + fref_gains[1] * Zw[1, a] + fref_gains[2] * Zw[2, a]
                nw = 0.0
                for b2 in range(m):
                    nw += instant_normals[o, b2] * W_gamma[b2, a]
                drive += nw * f
            upper[lo + h] = vn + drive + g0 * psi
            min_upper = min(min_upper, upper[lo + h])
    if min_upper >= 0.0:
        return min_upper
    nV = np.empty(m)
    for o in range(n_obs):
        lo = o * rows
        for j in range(h):
            nn = 0.0
            for i in range(m):
                s = 0.0
                for a in range(m):
                    s += normals[o, j, a] * V[a, i]
                nV[i] = s
                nn += s * s * St2[j, i]
            scale = 1.0 / math.sqrt(max(nn, 1e-24))
            for i in range(m):
                g = nV[i] * scale
                for col in range(h):
                    C[lo + j, i * h + col] = g * neg_St[j, i, col]
            upper[lo + j] *= scale
        if instant:
            nn = 0.0
            for i in range(m):
                s = 0.0
                for a in range(m):
                    s += instant_normals[o, a] * VL[a, i]
                nV[i] = s
                nn += s * s
            scale = 1.0 / max(math.sqrt(nn), 1e-12)
            for i in range(m):
                C[lo + h, i * h] = nV[i] * scale
            upper[lo + h] *= scale
    return min_upper


@numba.njit(
    types.none(
        IN1, IN2, F8, F8, F8, F8, F8, F8, F8, OUT2, OUT2, OUT3, OUT3, OUT2, OUT3, OUT2, OUT2, OUT2, OUT2
    ),
    cache=True,
)  # fmt: skip
def build_condensed(
    mobility: np.ndarray,
    V: np.ndarray,
    stiffness: float,
    damping: float,
    gamma: float,
    step: float,
    q_position: float,
    q_velocity: float,
    r_input: float,
    alpha: np.ndarray,
    beta: np.ndarray,
    P: np.ndarray,
    Pv: np.ndarray,
    mp: np.ndarray,
    neg_St: np.ndarray,
    St2: np.ndarray,
    VL: np.ndarray,
    W_gamma: np.ndarray,
    H: np.ndarray,
) -> None:
    """Everything of Eqs. 47, 50, 55 and 62 that depends on the model only (``MpviProblem._build``).

    Per modal axis ``i`` (``a_i = k lambda_i``, ``b_i = d lambda_i``): ``alpha_i, beta_i`` at ``j T``,
    j = 0..h (closed-form 2x2 exponential of
    :func:`pandahrc.mpvi.impedance_model.transition_coefficients`), the Markov parameters
    ``g_n = (1/k) [alpha_{n+1} - alpha_n, -a (beta_{n+1} - beta_n)]`` and the lower Toeplitz
    ``P_i``, ``Pv_i`` (Eq. 50, :class:`pandahrc.mpvi.prediction.CondensedPrediction`); the map to
    ``X^r``, the rows ``-(P + V/gamma)_j`` and their squared norms, ``V diag(lambda) / gamma``,
    ``W / gamma`` and the block-diagonal Hessian ``q_p P^T P + q_v Pv^T Pv + r I`` (Eq. 62).
    Shapes: ``alpha``/``beta`` (m, h + 1), ``P``/``Pv`` (m, h, h), ``mp`` (2 h m, (2 + 3 h) m),
    ``neg_St`` (h, m, h), ``St2`` (h, m), ``H`` (m h, m h) (off-diagonal blocks left untouched).
    """
    m = mobility.shape[0]
    h = P.shape[1]
    a = np.empty(m)
    b = np.empty(m)
    for i in range(m):
        a[i] = stiffness * mobility[i]
        b[i] = damping * mobility[i]
        s = -0.5 * b[i]
        mu2 = 0.25 * b[i] * b[i] - a[i]
        w = math.sqrt(abs(mu2))
        for j in range(h + 1):
            t = step * j
            wt = w * t
            if mu2 < 0.0:
                cosine = math.cos(wt)
                sine = math.sin(wt)
            else:
                cosine = math.cosh(wt)
                sine = math.sinh(wt)
            if wt < 1e-7:
                shc = t
            else:
                shc = sine / (w if w > 0.0 else 1.0)
            decay = math.exp(s * t)
            alpha[i, j] = decay * (cosine - s * shc)
            beta[i, j] = decay * shc
        for j in range(h):
            for col in range(h):
                if j >= col:
                    n = j - col
                    P[i, j, col] = (alpha[i, n + 1] - alpha[i, n]) / stiffness
                    Pv[i, j, col] = -a[i] * (beta[i, n + 1] - beta[i, n]) / stiffness
                else:
                    P[i, j, col] = 0.0
                    Pv[i, j, col] = 0.0
    # G[i, r, k]: modal response of [pos; pos + vel / gamma] at steps 1..h to [eps_0, eps_dot_0, U^r]
    G = np.zeros((m, 2 * h, 2 + h))
    for i in range(m):
        for j in range(h):
            al, be = alpha[i, j + 1], beta[i, j + 1]
            G[i, j, 0] = al
            G[i, j, 1] = be
            G[i, h + j, 0] = al - a[i] * be / gamma
            G[i, h + j, 1] = be + (al - b[i] * be) / gamma
            for col in range(h):
                G[i, j, 2 + col] = P[i, j, col]
                G[i, h + j, 2 + col] = P[i, j, col] + Pv[i, j, col] / gamma
    nz = (2 + h) * m
    for r in range(mp.shape[0]):
        for c in range(mp.shape[1]):
            mp[r, c] = 0.0
    for r in range(2 * h):
        for aa in range(m):
            for k in range(2 + h):
                for bb in range(m):
                    s = 0.0
                    for i in range(m):
                        s += V[aa, i] * G[i, r, k] * V[bb, i]
                    mp[r * m + aa, k * m + bb] = -s
    hm = h * m
    for r in range(hm):
        mp[r, nz + r] = 1.0
        mp[hm + r, nz + r] = 1.0
        mp[hm + r, nz + hm + r] = 1.0 / gamma
    for j in range(h):
        for i in range(m):
            s2 = 0.0
            for col in range(h):
                x = G[i, h + j, 2 + col]
                neg_St[j, i, col] = -x
                s2 += x * x
            St2[j, i] = s2
    for aa in range(m):
        for i in range(m):
            VL[aa, i] = V[aa, i] * (mobility[i] / gamma)
    for aa in range(m):
        for bb in range(m):
            s = 0.0
            for i in range(m):
                s += VL[aa, i] * V[bb, i]
            W_gamma[aa, bb] = s
    for i in range(m):
        for r in range(h):
            for c in range(h):
                s = 0.0
                for j in range(h):
                    s += q_position * P[i, j, r] * P[i, j, c] + q_velocity * Pv[i, j, r] * Pv[i, j, c]
                if r == c:
                    s += r_input
                H[i * h + r, i * h + c] = s
