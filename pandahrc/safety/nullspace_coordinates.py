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

from typing import NamedTuple

import numpy as np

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
