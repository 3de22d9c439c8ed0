"""Null-space coordinates of a 7-DOF arm with a 6-D main task (Paper V Sec. 2, r = n - m = 1).

``Z`` (1 x 7, unit) spans the null space of ``J`` (``J Z^T = 0``, Eq. 5). With the weighting
``W = M`` (Sec. 2.2: the null-space torque then causes no EE acceleration) the null-space
velocity Jacobian is ``N = (Z M Z^T)^-1 Z M`` (Eq. 6; the paper prints ``(Z^T Z)^-1 Z^T``, which
is the ``W = I`` case and is *not* dynamically consistent; the ``W = M`` reading is the one
Sec. 2.2 relies on), ``v_N = N dq``, ``M_N = Z M Z^T``, and ``tau_ns = N^T F_N`` satisfies
``J M^-1 N^T = J Z^T / M_N = 0``. The sign of ``Z`` is kept continuous between calls; every
quantity used by the filters is invariant to it anyway.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.linalg.lapack import dgeqrf, dormqr

_COLS = np.array([[j for j in range(7) if j != i] for i in range(7)])
_SIGNS = np.array([(-1.0) ** i for i in range(7)])


class NullspaceTerms(NamedTuple):
    Z: np.ndarray  # (7,) unit vector spanning null(J) (Eq. 5)
    inertia: float  # M_N = Z M Z^T [kg m^2]
    N: np.ndarray  # (7,) (Z M Z^T)^-1 Z M (Eq. 6, W = M)
    velocity: float  # v_N = N dq (Eq. 6) [rad/s]


def nullspace_vector(J: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
    """Unit ``Z`` with ``J Z^T = 0`` from the signed 6x6 minors of ``J`` (generalised cross product)."""
    minors = np.linalg.det(np.transpose(J[:, _COLS], (1, 0, 2)))
    z = _SIGNS * minors
    norm = float(np.linalg.norm(z))
    if norm < 1e-12:
        raise ValueError("Jacobian is singular: the null space is not one-dimensional")
    z /= norm
    if previous is not None and float(z @ previous) < 0.0:
        z = -z
    return z


def nullspace_vector_qr(J: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
    """The unit ``Z`` of :func:`nullspace_vector` (same sign convention) by a Householder QR of ``J^T``.

    ``J^T = Q R`` (7x6): the last column ``q_7`` of ``Q`` spans ``null(J)``, and since
    ``[J^T, q_7] = Q [R, e_7]`` with ``det Q = 1`` (six reflectors), ``det [J^T, q_7] = prod(diag R)``;
    the minors vector ``z`` of :func:`nullspace_vector` has ``det [J^T, z] = |z|^2 > 0`` and
    ``|z| = |prod(diag R)|`` (Cauchy-Binet), so ``Z = sign(prod(diag R)) q_7`` and the singularity
    test is the same. Two LAPACK calls (~5 us) instead of seven 6x6 determinants (~16 us).
    """
    qr, tau, _, info = dgeqrf(J.T)  # J C-contiguous: J.T is Fortran-ordered, no copy
    if info != 0:
        raise ValueError(f"QR of the Jacobian failed (dgeqrf info {info})")
    det = math.prod(qr.diagonal().tolist())
    if abs(det) < 1e-12:
        raise ValueError("Jacobian is singular: the null space is not one-dimensional")
    q7 = dormqr("L", "N", qr, tau, _E7, 7)[0][:, 0]
    z = q7 if det > 0.0 else -q7
    if previous is not None and float(z @ previous) < 0.0:
        z = -z
    return z


_E7 = np.zeros((7, 1))
_E7[6, 0] = 1.0


def nullspace_terms_fast(
    J: np.ndarray, M: np.ndarray, dq: np.ndarray, previous: np.ndarray | None = None
) -> NullspaceTerms:
    """:func:`nullspace_terms` with :func:`nullspace_vector_qr` (Eqs. 5-6, ``W = M``)."""
    Z = nullspace_vector_qr(J, previous)
    ZM = M @ Z  # M symmetric: Z M = (M Z)^T
    inertia = float(ZM @ Z)
    N = ZM / inertia
    return NullspaceTerms(Z, inertia, N, float(N @ dq))


def nullspace_terms(
    J: np.ndarray, M: np.ndarray, dq: np.ndarray, previous: np.ndarray | None = None
) -> NullspaceTerms:
    Z = nullspace_vector(J, previous)
    ZM = Z @ M
    inertia = float(ZM @ Z)
    N = ZM / inertia
    return NullspaceTerms(Z, inertia, N, float(N @ dq))


def nullspace_torque(
    terms: NullspaceTerms, stiffness: float, damping: float, posture_error: np.ndarray
) -> np.ndarray:
    """``tau_ns = N^T (k_n Z dq_err - d_n v_N)`` with ``dq_err = q_D - q`` (Eq. 15) [Nm]."""
    return terms.N * (stiffness * float(terms.Z @ posture_error) - damping * terms.velocity)
