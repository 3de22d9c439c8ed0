"""Iterative reference learning control (IRLC), Paper III Sec. 3.

Update law (Eq. 13) of the Cartesian impedance reference after iteration ``i``::

    xi_d^{i+1} = xi_d^i + beta K^-1 D [ R (xi_R - xi^i) + (dxi_R - dxi^i) ],    xi_d^0 = xi_R

with ``R = D^-1 (K - Upsilon) > 0`` (Eq. 14), i.e. ``Upsilon = K - D R``. It is the reference
form of the force feed-forward update ``F_ff^{i+1} = F_ff^i + beta D zeta^i`` (Eq. 15) with
``zeta = de + R e`` (Eq. 16), because shifting the impedance reference by ``d xi_d`` adds the
force ``K d xi_d``.

Reading of the velocity term: Paper III derives (12)-(13) with ``dxi_R = 0`` (a set-point),
which leaves ``-dxi^i`` in Eq. 13. For a time-indexed reference (a demonstration) the
physically consistent error derivative is ``de = dxi_R - dxi``; with the literal ``-dxi`` the
update would keep shifting a perfectly tracked moving reference by ``-beta K^-1 D dxi_R``.
:class:`IrlcGains` ``reference_velocity=True`` (default) uses ``de``; ``False`` is the literal
Eq. 13. Both satisfy the closed form (Eq. 17), implemented by :func:`closed_form_reference`.

All signals are (N, 6) arrays in the pose chart of :mod:`pandahrc.learning.pose_trajectory`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from pandahrc.learning.pose_trajectory import SAMPLE_PERIOD, time_derivative


def _vec6(values: Sequence[float] | np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float).reshape(-1)
    if arr.size == 2:
        arr = np.repeat(arr, 3)
    if arr.shape != (6,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} needs 6 (or translation, rotation) finite values, got {arr.tolist()}")
    return arr


@dataclass
class IrlcGains:
    """Impedance and learning parameters of Paper III Sec. 4.2 (diagonal, SI units).

    Defaults: K = 150 N/m / 15 N/rad, D = 50 Ns/m / 10 Ns/rad, beta = 0.5,
    R = 2.5 (translation) / 0.92 (rotation) [1/s].
    """

    stiffness: np.ndarray = field(default_factory=lambda: np.array([150.0] * 3 + [15.0] * 3))  # K
    damping: np.ndarray = field(default_factory=lambda: np.array([50.0] * 3 + [10.0] * 3))  # D
    beta: float = 0.5  # learning gain, 0 < beta < 2 (Theorem 3.1 uses beta < 2)
    position_gain: np.ndarray = field(default_factory=lambda: np.array([2.5] * 3 + [0.92] * 3))  # R [1/s]
    reference_velocity: bool = True  # de = dxi_R - dxi (True) or the literal -dxi of Eq. 13

    def __post_init__(self) -> None:
        self.stiffness = _vec6(self.stiffness, "stiffness K")
        self.damping = _vec6(self.damping, "damping D")
        self.position_gain = _vec6(self.position_gain, "position gain R")
        if np.any(self.stiffness <= 0) or np.any(self.damping <= 0):
            raise ValueError("K and D must be positive definite (diagonal > 0)")
        if not 0.0 < self.beta < 2.0:
            raise ValueError(f"beta must be in (0, 2) (Theorem 3.1), got {self.beta}")
        if np.any(self.position_gain <= 0):
            raise ValueError("R = D^-1 (K - Upsilon) must be > 0 (Eq. 14)")

    @property
    def upsilon(self) -> np.ndarray:
        """``Upsilon = K - D R`` (Eq. 14 solved for Upsilon), diagonal [N/m; Nm/rad]."""
        return self.stiffness - self.damping * self.position_gain

    @property
    def update_gain(self) -> np.ndarray:
        """``beta K^-1 D`` (Eq. 13), diagonal [s]."""
        return self.beta * self.damping / self.stiffness


class IterationSignals(NamedTuple):
    """What the update needs from one execution, on the reference's 1 ms grid."""

    xi: np.ndarray  # (N, 6) executed pose xi^i [m; rad]
    dxi: np.ndarray  # (N, 6) executed velocity dxi^i [m/s; rad/s]


def error_signal(xi_R: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """``e = xi_R - xi`` (Eq. 11) [m; rad]."""
    return np.asarray(xi_R, dtype=float) - np.asarray(xi, dtype=float)


def zeta_signal(
    gains: IrlcGains, xi_R: np.ndarray, xi: np.ndarray, dxi: np.ndarray, dxi_R: np.ndarray | None = None
) -> np.ndarray:
    """``zeta = de + R e`` (Eq. 16) [m/s; rad/s]; ``de = dxi_R - dxi`` or ``-dxi`` (see module doc)."""
    e = error_signal(xi_R, xi)
    de = -np.asarray(dxi, dtype=float)
    if gains.reference_velocity:
        de = de + (time_derivative(xi_R) if dxi_R is None else np.asarray(dxi_R, dtype=float))
    return de + gains.position_gain * e


def irlc_update(
    gains: IrlcGains,
    xi_d: np.ndarray,
    xi_R: np.ndarray,
    signals: IterationSignals,
    dxi_R: np.ndarray | None = None,
) -> np.ndarray:
    """Eq. 13: ``xi_d^{i+1} = xi_d^i + beta K^-1 D zeta^i`` (N, 6) [m; rad]."""
    zeta = zeta_signal(gains, xi_R, signals.xi, signals.dxi, dxi_R)
    return np.asarray(xi_d, dtype=float) + gains.update_gain * zeta


def closed_form_reference(
    gains: IrlcGains,
    xi_R: np.ndarray,
    executions: Sequence[IterationSignals],
    dxi_R: np.ndarray | None = None,
) -> np.ndarray:
    """Eq. 17: the reference after ``N = len(executions)`` updates from ``xi_d^0 = xi_R``::

        xi_d^N = xi_R + beta K^-1 D [ R (N xi_R - sum_j xi^j) + (N dxi_R - sum_j dxi^j) ]

    (the ``N dxi_R`` term is absent with ``reference_velocity=False``, the literal Eq. 17).
    """
    n = len(executions)
    xi_R = np.asarray(xi_R, dtype=float)
    if n == 0:
        return xi_R.copy()
    sum_xi = np.sum([s.xi for s in executions], axis=0)
    sum_dxi = np.sum([s.dxi for s in executions], axis=0)
    velocity_term = -sum_dxi
    if gains.reference_velocity:
        velocity_term = velocity_term + n * (time_derivative(xi_R) if dxi_R is None else dxi_R)
    return xi_R + gains.update_gain * (gains.position_gain * (n * xi_R - sum_xi) + velocity_term)


def performance_index(gains: IrlcGains, zeta: np.ndarray, dt: float = SAMPLE_PERIOD) -> float:
    """``V^i = beta int_0^tF zeta^T D zeta dt`` (Eq. 21), trapezoidal rule [J].

    With ``zeta`` in m/s (rad/s) and D in Ns/m (Nms/rad) the integrand is a power [W], so V
    is an energy [J]; translation and rotation parts add.
    """
    integrand = np.einsum("ij,j,ij->i", zeta, gains.damping, zeta)
    return float(gains.beta * np.trapezoid(integrand, dx=dt))


def performance_index_change(
    gains: IrlcGains, zeta_i: np.ndarray, zeta_next: np.ndarray, dt: float = SAMPLE_PERIOD
) -> float:
    """``dV^i = V^{i+1} - V^i = beta int [dzeta^T D dzeta + 2 dzeta^T D zeta^i] dt`` (Eq. 22 - Eq. 21) [J].

    ``dzeta = zeta^{i+1} - zeta^i``. This identity is what Eq. 24 rewrites with the error
    dynamics (23); evaluated on measured signals it needs no model assumption.
    """
    dz = np.asarray(zeta_next, dtype=float) - np.asarray(zeta_i, dtype=float)
    D = gains.damping
    integrand = np.einsum("ij,j,ij->i", dz, D, dz) + 2.0 * np.einsum("ij,j,ij->i", dz, D, zeta_i)
    return float(gains.beta * np.trapezoid(integrand, dx=dt))
