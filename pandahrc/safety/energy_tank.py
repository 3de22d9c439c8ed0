"""Passivity-based energy tank (Paper IV Sec. 2.2 and 3.5; Paper V Sec. 4.4).

Tank state ``z`` with stored energy ``T = z^2 / 2`` (Eq. 9) and ``dT/dt = phi P_D - sigma P_K``
(Eqs. 8, 10). Over one control interval ``[t_s, t_f]`` of length ``eta`` the filters book

    E_D = integral of P_D = eta/2 [dxi_dot - alpha dxi]^T D' [dxi_dot - alpha dxi]   (Eq. 67, 58)
    E_K = integral of P_K = 1/2 dxi^T (K'(t_f) - K'(t_s)) dxi                          (Eq. 66, 59)
    T(t_f) = T(t_s) + phi E_D - sigma E_K >= delta                                     (Eq. 64)

with ``phi = 0`` when ``T >= T_bar`` (storage disabled) and ``sigma = 1`` when the stiffness
grows (``E_K > 0``), else ``sigma = phi`` (Sec. 2.2; Eq. 62 needs ``sigma = 1`` for ``dK'/dt > 0``).
``P_D`` uses the strict Lyapunov function of Lemma 3.2 (Eq. 52): its ``alpha`` obeys Eq. 53
(Cartesian) or Eq. 19 (null space); :func:`cartesian_alpha` and :func:`nullspace_alpha` return
``alpha_fraction`` times that bound (strictly inside it).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from pandahrc.safety.parameters import TankParameters


class TankUpdate(NamedTuple):
    """One booking of the tank; every field gives its formula and unit."""

    energy_before: float  # T(t_s) [J]
    energy: float  # T(t_f) = T(t_s) + phi E_D - sigma E_K (Eq. 64) [J]
    stored: float  # phi E_D [J]
    extracted: float  # sigma E_K [J]
    phi: float  # 1 if T(t_s) < T_bar else 0 (Eq. 8)
    sigma: float  # 1 if E_K > 0 else phi (Sec. 2.2)
    state: float  # z = sqrt(2 T(t_f)) (Eq. 9) [sqrt(J)]


class EnergyTank:
    """The reservoir; :meth:`book` applies Eq. 64 for one interval."""

    def __init__(self, params: TankParameters | None = None) -> None:
        self.params = params or TankParameters()
        self.params.check()
        self.energy = float(self.params.initial_energy)

    def reset(self) -> None:
        self.energy = float(self.params.initial_energy)

    @property
    def phi(self) -> float:
        """Storage switch of Eq. 8: 0 at or above the ceiling ``T_bar``."""
        return 0.0 if self.energy >= self.params.ceiling else 1.0

    @property
    def state(self) -> float:
        """``z = sqrt(2 T)`` (Eq. 9)."""
        return math.sqrt(2.0 * max(self.energy, 0.0))

    def margin(self, damping_energy: float, stiffness_energy: float) -> float:
        """``T(t_f) - delta`` if the interval were booked (Eq. 65 as a margin) [J]."""
        phi = self.phi
        sigma = 1.0 if stiffness_energy > 0.0 else phi
        return self.energy + phi * damping_energy - sigma * stiffness_energy - self.params.floor

    def book(self, damping_energy: float, stiffness_energy: float) -> TankUpdate:
        """Book ``E_D`` (>= 0) and ``E_K`` for one interval (Eq. 64)."""
        if damping_energy < 0.0:
            raise ValueError(f"dissipated energy E_D must be >= 0, got {damping_energy}")
        before = self.energy
        phi = self.phi
        sigma = 1.0 if stiffness_energy > 0.0 else phi
        stored, extracted = phi * damping_energy, sigma * stiffness_energy
        self.energy = before + stored - extracted
        return TankUpdate(before, self.energy, stored, extracted, phi, sigma, self.state)


def cartesian_alpha(
    stiffness: np.ndarray,
    damping: np.ndarray,
    inertia_max_eigenvalue: float,
    pose_error_norm: float,
    params: TankParameters,
) -> float:
    """``alpha = fraction * min(sqrt(l_m,K / l_M,Mxi), 2 l_m,K / l_M,D, l_m,D / (2 (l_M,Mxi + k_C |dxi|)))``
    (Eq. 53) for diagonal ``K``, ``D``."""
    return cartesian_alpha_of_extremes(
        float(np.min(stiffness)),
        float(np.min(damping)),
        float(np.max(damping)),
        inertia_max_eigenvalue,
        pose_error_norm,
        params,
    )


def cartesian_alpha_of_extremes(
    k_min: float,
    d_min: float,
    d_max: float,
    inertia_max_eigenvalue: float,
    pose_error_norm: float,
    params: TankParameters,
) -> float:
    """:func:`cartesian_alpha` (Eq. 53) from the extreme eigenvalues of diagonal ``K`` and ``D``
    (``l_m,K``, ``l_m,D``, ``l_M,D``), for a caller whose gains do not change between steps."""
    m_max = float(inertia_max_eigenvalue)
    bound = min(
        math.sqrt(k_min / m_max),
        2.0 * k_min / d_max,
        d_min / (2.0 * (m_max + params.coriolis_bound * pose_error_norm)),
    )
    return params.alpha_fraction * bound


def nullspace_alpha(
    stiffness: float, damping: float, inertia: float, error_norm: float, params: TankParameters
) -> float:
    """Eq. 19: ``alpha = fraction min(sqrt(k_n / l_M,MZ), 2 k_n / d_n, d_n / (2 (l_M,MZ + k_C |Z dq|)))``"""
    bound = min(
        math.sqrt(stiffness / inertia),
        2.0 * stiffness / damping,
        damping / (2.0 * (inertia + params.coriolis_bound * error_norm)),
    )
    return params.alpha_fraction * bound


def damping_energy(
    weights: np.ndarray, velocity: np.ndarray, error: np.ndarray, alpha: float, eta: float
) -> float:
    """``E_D = eta/2 (v - alpha e)^T diag(weights) (v - alpha e)`` (Eqs. 58, 67) [J]."""
    w = velocity - alpha * error
    return 0.5 * eta * float(w @ (weights * w))


def stiffness_energy(error: np.ndarray, stiffness_new: np.ndarray, stiffness_old: np.ndarray) -> float:
    """``E_K = 1/2 e^T (K'(t_f) - K'(t_s)) e`` (Eq. 66) [J] for diagonal stiffness."""
    return 0.5 * float(error @ ((stiffness_new - stiffness_old) * error))


def strict_lyapunov(
    inertia: np.ndarray, stiffness: np.ndarray, error: np.ndarray, velocity: np.ndarray, alpha: float
) -> float:
    """``V = 1/2 v^T M v + 1/2 e^T K e - alpha e^T M v`` (Lemma 3.2, Eq. 52; Paper V Eq. 18) [J]."""
    Mv = inertia @ velocity
    return 0.5 * float(velocity @ Mv) + 0.5 * float(error @ (stiffness * error)) - alpha * float(error @ Mv)
