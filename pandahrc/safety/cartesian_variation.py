"""From the QP correction to a stiffness/damping variation, paid for by the tank (Paper IV Eqs. 48-51, 64-67).

The correction ``du = u - k^d`` of the QP (Eq. 48) is read, per Cartesian axis ``j`` (diagonal
``K'``, ``D'``), as ``du_j = dK_j dxi_j - dD_j dxi_dot_j`` (Eq. 51), with ``K' = K + dK``,
``D' = D + dD`` (Eqs. 49-50). On the line of solutions the share ``s_j`` of ``du_j`` carried by the
stiffness gives ``dK_j = s_j du_j / dxi_j`` and ``dD_j = -(1 - s_j) du_j / dxi_dot_j``:

- ``s = 1`` is the paper's experiment (``D' = D``, the stiffness alone varies, Sec. 5);
- when the tank would fall below its floor (Eq. 65) the damping is raised (``dD >= 0``,
  Sec. 3.5): ``s_j = 1 - lambda`` with the smallest ``lambda`` in [0, 1] that keeps
  ``T(t_f) >= delta``; the tank margin is affine in ``lambda``, so this is closed form;
- an axis where only one share keeps ``K' >= k_min``, ``dD >= 0`` uses that one (``s = 1`` or 0);
- an axis where neither can represent ``du_j`` (``|dxi_j|`` and ``|dxi_dot_j|`` both below
  ``representable_threshold``, or the signs would need ``K' < k_min`` and ``dD < 0``) keeps
  ``K'_j = K_j``, ``D'_j = D_j``; its force is reported as ``residual`` and the work it does on
  the robot, ``max(0, residual^T dxi_dot) eta``, is drawn from the tank (an honest, conservative
  booking: the force is applied, safety first).

The applied force is always the QP's; this module only interprets it and books the energy.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pandahrc.safety.energy_tank import EnergyTank, TankUpdate, damping_energy, stiffness_energy
from pandahrc.safety.parameters import CartesianFilterParameters


class CartesianVariation(NamedTuple):
    """Varied impedance for one step; every field gives its formula and unit."""

    stiffness: np.ndarray  # K' = K + dK (Eq. 49), (6,) [N/m x3, Nm/rad x3]
    damping: np.ndarray  # D' = D + dD (Eq. 50), (6,) [Ns/m x3, Nms/rad x3]
    stiffness_share: np.ndarray  # s_j, share of du_j carried by dK (1 = stiffness only), (6,)
    residual: np.ndarray  # du - (dK dxi - dD dxi_dot) (Eq. 51 residual), (6,) [N; Nm]
    damping_energy: float  # E_D = eta/2 w^T D' w, w = dxi_dot - alpha dxi (Eq. 67) [J]
    stiffness_energy: float  # E_K = 1/2 dxi^T (K' - K'_prev) dxi + residual work (Eq. 66) [J]
    tank: TankUpdate  # T(t_f) = T(t_s) + phi E_D - sigma E_K (Eq. 64)
    damping_raised: bool  # lambda > 0 was needed to keep T >= delta
    tank_short: bool  # even lambda = 1 leaves T(t_f) < delta (reported, never hidden)


class CompliancePlanner:
    """Holds ``K'(t_s)`` between steps and the tank; :meth:`step` books one interval."""

    def __init__(self, params: CartesianFilterParameters, tank: EnergyTank, dt: float = 1e-3) -> None:
        self.params = params
        self.tank = tank
        self.dt = dt
        self.K = np.asarray(params.stiffness, dtype=float).copy()
        self.D = params.damping_vector().copy()
        # l_m,K, l_m,D, l_M,D of Eq. 53 (K and D are fixed for the planner's life)
        self.extremes = (float(np.min(self.K)), float(np.min(self.D)), float(np.max(self.D)))
        self.k_min = params.min_stiffness_fraction * self.K
        self.stiffness_prev = self.K.copy()

    def reset(self) -> None:
        self.stiffness_prev = self.K.copy()
        self.tank.reset()

    def step(
        self, du: np.ndarray, error: np.ndarray, velocity: np.ndarray, alpha: float
    ) -> CartesianVariation:
        """Interpret ``du`` (6,), with ``error = dxi = xi_d - xi`` (6,) and ``velocity = dxi_dot`` (6,)."""
        if not du.any():  # the filter's pass-through (du = 0 exactly): no mask to form
            return self._unvaried(error, velocity, alpha)
        active = np.abs(du) > 1e-12
        if not active.any():
            return self._unvaried(error, velocity, alpha)
        return self._varied(du, active, error, velocity, alpha)

    def _varied(
        self, du: np.ndarray, active: np.ndarray, error: np.ndarray, velocity: np.ndarray, alpha: float
    ) -> CartesianVariation:
        """:meth:`step` on the axes where ``active`` (``|du_j| > 1e-12``)."""
        eps = self.params.representable_threshold
        can_k = np.abs(error) > eps
        can_d = np.abs(velocity) > eps
        e_safe = np.where(can_k, error, 1.0)
        v_safe = np.where(can_d, velocity, 1.0)
        dk_full = np.where(can_k, du / e_safe, 0.0)
        dd_full = np.where(can_d, -du / v_safe, 0.0)
        k_ok = active & can_k & (self.K + dk_full >= self.k_min)
        d_ok = active & can_d & (dd_full >= 0.0)
        blend = k_ok & d_ok
        lost = active & ~k_ok & ~d_ok
        # s_j(lambda) = s0_j - lambda * slope_j
        s0 = np.where(k_ok, 1.0, 0.0)
        slope = np.where(blend, 1.0, 0.0)
        residual = np.where(lost, du, 0.0)
        residual_work = max(0.0, float(residual @ velocity)) * self.dt
        eta = self.dt

        def energies(lam: float) -> tuple[np.ndarray, np.ndarray, float, float]:
            s = s0 - lam * slope
            K_new = self.K + np.where(active & ~lost, s * dk_full, 0.0)
            D_new = self.D + np.where(active & ~lost, (1.0 - s) * dd_full, 0.0)
            E_D = damping_energy(D_new, velocity, error, alpha, eta)
            E_K = stiffness_energy(error, K_new, self.stiffness_prev) + residual_work
            return K_new, D_new, E_D, E_K

        # E_D and E_K are affine in lambda; the margin T + phi E_D - sigma E_K - delta is affine in
        # lambda within a regime of sigma, and with phi = 1 sigma = 1 in both regimes.
        lam = 0.0
        K_new, D_new, E_D, E_K = energies(0.0)
        margin0 = self.tank.margin(E_D, E_K)
        raised = short = False
        if margin0 < 0.0:
            if blend.any():
                K1, D1, E_D1, E_K1 = energies(1.0)
                margin1 = self.tank.margin(E_D1, E_K1)
                if margin1 >= 0.0:
                    lam = min(1.0, margin0 / (margin0 - margin1))
                    K_new, D_new, E_D, E_K = energies(lam)
                    if self.tank.margin(E_D, E_K) < 0.0:  # regime change of sigma: take the safe end
                        lam, K_new, D_new, E_D, E_K = 1.0, K1, D1, E_D1, E_K1
                else:
                    lam, K_new, D_new, E_D, E_K = 1.0, K1, D1, E_D1, E_K1
                    short = True
                raised = True
            else:
                short = True
        update = self.tank.book(E_D, E_K)
        self.stiffness_prev = K_new
        share = np.where(active & ~lost, s0 - lam * slope, 1.0)
        return CartesianVariation(K_new, D_new, share, residual, E_D, E_K, update, raised, short)

    def _unvaried(self, error: np.ndarray, velocity: np.ndarray, alpha: float) -> CartesianVariation:
        """:meth:`step` for ``du = 0`` (no axis varies; most steps), bit for bit the same numbers
        without the per-axis masks: ``K' = K``, ``D' = D``, ``s = 1``, no residual, and a tank short
        of its floor cannot be helped by raising a damping that does not vary."""
        K_new = self.K + 0.0
        D_new = self.D + 0.0
        E_D = damping_energy(D_new, velocity, error, alpha, self.dt)
        E_K = stiffness_energy(error, K_new, self.stiffness_prev) + 0.0
        short = self.tank.margin(E_D, E_K) < 0.0
        update = self.tank.book(E_D, E_K)
        self.stiffness_prev = K_new
        return CartesianVariation(K_new, D_new, np.ones(6), np.zeros(6), E_D, E_K, update, False, short)
