"""Theorem 3.1 of Paper III: convergence conditions (18)-(20) and the model form of dV (Eq. 24).

The proof bounds ``dV^i <= -int x^T Omega x dt`` (Eq. 33) with ``x = [d(de) ; R d(e)]`` and
(Eq. 34, written with the matrices the proof actually produces, Eqs. 28-32)::

    Omega = [[ A , B ], [ B^T, C ]]
    A = (2 - beta) D - 2 sym(R M_xi)                       -> g_e1 = lambda_m(A)          (18)
    C = (2 - beta) D - 2 sym(C_xi) + 2 R^-1 Upsilon        -> g_e2 = lambda_m(C)          (19)
    B = R^-1 Upsilon - R M_xi - C_xi                       -> sqrt(g_e1 g_e2) > sigma_max(B)  (20)

Two readings are evaluated, because the paper states (18)-(20) with products of extreme
eigenvalues of separate matrices (``(2 - beta) lambda_m(D) - 2 R lambda_M(M_xi)``), which mix
units (kg with kg m^2) once R and D differ between translation and rotation:

- ``per_dof`` (the reading under which the paper's choice beta = 0.5, R = 2.5 / 0.92 follows
  from the conditions): (18)-(20) per Cartesian DOF ``j`` with the scalars ``D_j``, ``R_j``,
  ``Upsilon_j``, ``M_xi,jj``, ``C_xi,jj``; the coupling of Eq. 20 is ``|Upsilon_j / R_j - R_j M_jj - C_jj|``.
- ``coupled`` (what ``Omega >= 0`` needs for the full 6x6 matrices): ``g_e1 = lambda_m(A)``,
  ``g_e2 = lambda_m(C)``, coupling ``sigma_max(B)`` with the blocks above; stricter, because the
  translation-rotation cross terms of ``M_xi`` (kg m) enter ``A`` and ``B``.

``lambda_M`` of the non-symmetric ``C_xi`` is read as that of its symmetric part (it enters
through a quadratic form), ``lambda_M(||B||)`` as the largest singular value.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from pandahrc.learning.cartesian_dynamics import CartesianTerms
from pandahrc.learning.irlc import IrlcGains
from pandahrc.learning.pose_trajectory import time_derivative


def _sym(X: np.ndarray) -> np.ndarray:
    return 0.5 * (X + X.T)


class ConditionMargins(NamedTuple):
    """Eqs. 18-20 at one state; every margin > 0 means the condition holds."""

    g_e1: float  # Eq. 18: min_j g_e1,j (per DOF) or lambda_m(A) (coupled) [Ns/m]
    g_e2: float  # Eq. 19: min_j g_e2,j or lambda_m(C) [Ns/m]
    slack20: float  # Eq. 20: min_j (sqrt(g_e1,j g_e2,j) - coupling_j) or sqrt(g_e1 g_e2) - sigma_max(B);
    #                  NaN when a g_e < 0 [Ns/m]
    omega_min: float  # lambda_m(Omega) (Eq. 34; per DOF: min over the 2x2 blocks), informative [Ns/m]

    @property
    def holds(self) -> bool:
        """(18) and (19) and (20)."""
        return self.g_e1 > 0.0 and self.g_e2 > 0.0 and bool(self.slack20 > 0.0)


def _slack(g1: np.ndarray, g2: np.ndarray, coupling: np.ndarray) -> float:
    if np.any(g1 <= 0) or np.any(g2 <= 0):
        return float("nan")
    return float(np.min(np.sqrt(g1 * g2) - coupling))


def condition_margins(gains: IrlcGains, terms: CartesianTerms, coupled: bool = False) -> ConditionMargins:
    """Eqs. 18-20 (and lambda_m of Eq. 34) for one state's ``M_xi``, ``C_xi``; see the module doc."""
    beta = gains.beta
    r = gains.position_gain
    rinv_u = gains.upsilon / r
    if not coupled:
        d = gains.damping
        m = np.diag(terms.M_xi)
        c = np.diag(terms.C_xi)
        g1 = (2.0 - beta) * d - 2.0 * r * m
        g2 = (2.0 - beta) * d - 2.0 * c + 2.0 * rinv_u
        cp = np.abs(rinv_u - r * m - c)
        # lambda_m of [[g1, b], [b, g2]] per DOF
        omega = 0.5 * (g1 + g2) - np.sqrt(0.25 * (g1 - g2) ** 2 + cp**2)
        return ConditionMargins(float(g1.min()), float(g2.min()), _slack(g1, g2, cp), float(omega.min()))
    D = np.diag(gains.damping)
    R = np.diag(r)
    RinvU = np.diag(rinv_u)
    A = _sym((2.0 - beta) * D - 2.0 * R @ terms.M_xi)
    C = _sym((2.0 - beta) * D - 2.0 * terms.C_xi + 2.0 * RinvU)
    B = RinvU - R @ terms.M_xi - terms.C_xi
    g1 = float(np.linalg.eigvalsh(A)[0])
    g2 = float(np.linalg.eigvalsh(C)[0])
    coupling = float(np.linalg.norm(B, 2))
    omega = np.block([[A, B], [B.T, C]])
    slack = _slack(np.array([g1]), np.array([g2]), np.array([coupling]))
    return ConditionMargins(g1, g2, slack, float(np.linalg.eigvalsh(omega)[0]))


class TrajectoryConditions(NamedTuple):
    """Eqs. 18-20 checked at every evaluated sample of one execution ("for all t in [0, t_F]")."""

    holds: bool  # all samples satisfy (18), (19) and (20)
    fraction: float  # share of samples where all three hold [-]
    g_e1_min: float  # min over t of g_e1 [Ns/m]
    g_e2_min: float  # min over t of g_e2 [Ns/m]
    slack20_min: float  # min over t of the Eq. 20 slack (NaN where a g_e < 0 everywhere) [Ns/m]


def conditions_along(
    gains: IrlcGains, terms: Sequence[CartesianTerms], coupled: bool = False
) -> TrajectoryConditions:
    """Theorem 3.1's conditions at each given sample (see :func:`condition_margins`)."""
    if not terms:
        raise ValueError("no samples to check the conditions on")
    margins = [condition_margins(gains, t, coupled) for t in terms]
    ok = np.array([m.holds for m in margins])
    slack = np.array([m.slack20 for m in margins])
    return TrajectoryConditions(
        holds=bool(ok.all()),
        fraction=float(ok.mean()),
        g_e1_min=float(min(m.g_e1 for m in margins)),
        g_e2_min=float(min(m.g_e2 for m in margins)),
        slack20_min=float(np.nanmin(slack)) if np.any(np.isfinite(slack)) else float("nan"),
    )


def performance_change_model(
    gains: IrlcGains,
    zeta_i: np.ndarray,
    zeta_next: np.ndarray,
    e_i: np.ndarray,
    e_next: np.ndarray,
    terms: Sequence[CartesianTerms],
    stride: int,
    dt: float,
) -> float:
    """Eq. 24 evaluated along iteration ``i`` with its ``M_xi``, ``C_xi`` (model form of dV^i) [J]::

        dV^i = int [ beta dzeta^T D dzeta - 2 dzeta^T M_xi d(dzeta)/dt
                     - 2 dzeta^T (C_xi + D - M_xi R) dzeta - 2 dzeta^T (M_xi R^2 - C_xi R + Upsilon) de ] dt

    ``dzeta = zeta^{i+1} - zeta^i``, ``de = e^{i+1} - e^i``. The sign of D in the third term follows
    Eqs. 23 and 26 (Eq. 24 as printed has ``C_xi - D``, a typo); the order ``M_xi R`` is the one
    the derivation from Eq. 12 gives (R commutes with the diagonal D, not with M_xi). ``terms``
    holds ``M_xi, C_xi`` at every ``stride``-th sample of iteration ``i``; the integral is taken on
    that sub-grid. Equal to :func:`pandahrc.learning.irlc.performance_index_change` only as far
    as the error dynamics (23) hold (no contact, ``M_xi``, ``C_xi`` equal in both iterations).
    """
    dz = np.asarray(zeta_next) - np.asarray(zeta_i)
    ddz = time_derivative(dz, dt)
    de = np.asarray(e_next) - np.asarray(e_i)
    D = np.diag(gains.damping)
    R = np.diag(gains.position_gain)
    U = np.diag(gains.upsilon)
    idx = np.arange(0, dz.shape[0], stride)[: len(terms)]
    vals = np.empty(idx.size)
    for n, (k, t) in enumerate(zip(idx, terms, strict=False)):
        z, zd, ek = dz[k], ddz[k], de[k]
        M, C = t.M_xi, t.C_xi
        vals[n] = (
            gains.beta * z @ D @ z
            - 2.0 * z @ M @ zd
            - 2.0 * z @ (C + D - M @ R) @ z
            - 2.0 * z @ (M @ R @ R - C @ R + U) @ ek
        )
    return float(np.trapezoid(vals, dx=stride * dt))
