"""The 1-step SCBF formulation of Paper IV (Eqs. 31, 40-47) on translation: MPVI's baseline and fallback.

A minimal equivalent of Paper IV's Cartesian filter, on translation (joint-space Coriolis
compensated, so Paper IV's ``Phi = (M_xi^-1 C_xi)_tt`` reduces to the neglected drift and is 0;
``Gamma = W`` of :func:`pandahrc.mpvi.impedance_model.translational_mobility`):

    d_rho = rho - rho_obs,  v = rho_dot
    h = sqrt(2 a_br (|d_rho| - D_s)) + d_rho^T v / |d_rho|                       (Eq. 31)
    A_CBF = -d_rho^T W                                                            (Eq. 43)
    b_CBF = a_br d_rho^T v / sqrt(2 a_br (|d_rho| - D_s)) + |v|^2 - (d_rho^T v)^2 / |d_rho|^2
            + |d_rho| gamma h^Z                                                   (Eq. 44, Phi = 0)
    u* = argmin 1/2 |u - k^d|^2  s.t.  A_CBF u <= b_CBF                            (Eqs. 45-47)

``u`` is the gravity-compensated force ``F + F_ext`` (Eq. 16) and ``k^d = F_ref + F_ext`` the
nominal impedance (Eq. 22), so the force added to the reference impedance force is
``u* - k^d``. ``D_s`` of Paper IV is the whole protective radius (here ``R``). For one obstacle
the QP's solution is the closed-form projection on the half-space; for several, Hildreth's dual
coordinate ascent (exact for an identity Hessian). It is always feasible (``W`` is positive
definite, so ``A_CBF != 0`` away from the obstacle centre), which is why MPVI uses it as its
fallback. ``|d_rho| - D_s`` is floored at 1e-9 m inside the sphere (the square root is then ~0
and the constraint pushes outward). ``h^Z`` is ``sign(h) |h|^Z`` (odd ``Z``).
"""

from __future__ import annotations

import math

import numpy as np


def one_step_constraint(
    rho: np.ndarray,
    v: np.ndarray,
    W: np.ndarray,
    center: np.ndarray,
    radius: float,
    gamma: float,
    a_br: float,
    Z: int,
) -> tuple[np.ndarray, float, float]:
    """``(A_CBF (m,), b_CBF, h)`` of Paper IV Eqs. 31, 43-44 for one sphere of radius ``radius``."""
    d = rho - center
    dist = float(np.linalg.norm(d))
    dist = max(dist, 1e-9)
    root = math.sqrt(2.0 * a_br * max(dist - radius, 1e-9))
    dv = float(d @ v)
    h = root + dv / dist
    kappa = gamma * math.copysign(abs(h) ** Z, h)
    A = -(W @ d)
    b = a_br * dv / root + float(v @ v) - dv * dv / (dist * dist) + dist * kappa
    return A, b, h


def project_halfspaces(k: np.ndarray, A: np.ndarray, b: np.ndarray, iterations: int = 100) -> np.ndarray:
    """``argmin 1/2 |u - k|^2 s.t. A u <= b`` (Hildreth; one constraint: exact in one pass)."""
    if A.shape[0] == 1:
        a = A[0]
        viol = float(a @ k) - float(b[0])
        return k - (viol / float(a @ a)) * a if viol > 0.0 else k.copy()
    lam = np.zeros(A.shape[0])
    norms = np.einsum("ij,ij->i", A, A)
    u = k.copy()
    for _ in range(iterations):
        changed = False
        for i in range(A.shape[0]):
            step = (float(A[i] @ u) - float(b[i])) / norms[i]
            new = max(0.0, lam[i] + step)
            changed |= new != lam[i]
            u -= (new - lam[i]) * A[i]
            lam[i] = new
        if not changed:  # a sweep that moved no multiplier is a fixed point: the rest repeat it
            break
    return u


def one_step_correction(
    rho: np.ndarray,
    v: np.ndarray,
    W: np.ndarray,
    nominal: np.ndarray,
    centers: np.ndarray,
    radii: np.ndarray,
    gamma: float,
    a_br: float,
    Z: int,
) -> tuple[np.ndarray, float]:
    """Force added to the reference impedance force (``u* - k^d``, [N]) and min Paper IV ``h`` [m/s].

    ``nominal`` = ``k^d`` (translation) = reference impedance force + estimated external force.
    """
    if centers.shape[0] == 0:
        return np.zeros_like(nominal), math.inf
    rows, bounds, hs = [], [], []
    for c, r in zip(centers, radii, strict=True):
        A, b, h = one_step_constraint(rho, v, W, c, float(r), gamma, a_br, Z)
        rows.append(A)
        bounds.append(b)
        hs.append(h)
    u = project_halfspaces(nominal, np.asarray(rows), np.asarray(bounds))
    return u - nominal, min(hs)


def compliance_realization(
    correction: np.ndarray,
    e_p: np.ndarray,
    e_v: np.ndarray,
    stiffness: float,
    damping: float,
    max_factor: float = 10.0,
    min_stiffness_fraction: float = 0.05,
    threshold: float = 1e-4,
) -> np.ndarray:
    """The part of ``correction`` a diagonal stiffness/damping variation can produce (Paper IV Eqs. 48-51).

    Paper IV applies the QP's force as a compliance variation: per Cartesian axis ``j``
    ``du_j = dK_j e_j + dD_j e_dot_j`` (Eq. 51 with ``e = rho_d - rho`` and ``e_dot`` the velocity
    the damping acts on, ``-rho_dot`` for Eq. 22) with ``K' = K + dK`` in S++ (here
    ``K' >= min_stiffness_fraction K``, as :mod:`pandahrc.safety.cartesian_variation`) and the
    damping only raised (``dD >= 0``, Sec. 3.5). The paper bounds neither from above; an impedance
    the robot can render needs a bound, here ``K' <= max_factor K`` and ``D' <= max_factor D``
    (a reading, not the paper's). The reachable ``du_j`` is the sum of the two intervals
    ``dK e_j`` and ``dD e_dot_j`` (a term whose factor is below ``threshold`` in magnitude
    contributes nothing); the correction is clipped to it, axis by axis. Without error or
    velocity along an axis no force can be added there: a robot held on the sphere by the
    filter cannot be pushed around it (the paper's 1-step robot "got stuck", Secs. 6.3, 6.5).
    """
    out = np.empty_like(correction)
    dk_lo, dk_hi = (min_stiffness_fraction - 1.0) * stiffness, (max_factor - 1.0) * stiffness
    dd_hi = (max_factor - 1.0) * damping
    for j in range(correction.size):
        lo = hi = 0.0
        e, ed = float(e_p[j]), float(e_v[j])
        if abs(e) > threshold:
            a, b = dk_lo * e, dk_hi * e
            lo, hi = min(a, b), max(a, b)
        if abs(ed) > threshold:
            a = dd_hi * ed
            lo, hi = lo + min(a, 0.0), hi + max(a, 0.0)
        out[j] = min(max(float(correction[j]), lo), hi)
    return out
