"""Energy tank bookkeeping (Paper IV Eqs. 8-10, 64-67; Paper V Eqs. 38-43)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pandahrc.safety.energy_tank import (
    EnergyTank,
    cartesian_alpha,
    cartesian_alpha_of_extremes,
    damping_energy,
    nullspace_alpha,
    stiffness_energy,
    strict_lyapunov,
)
from pandahrc.safety.parameters import TankParameters


def test_booking_follows_eq_64_with_phi_and_sigma():
    tank = EnergyTank(TankParameters(initial_energy=1.0, floor=0.1, ceiling=1.5))
    u = tank.book(0.3, 0.1)  # store 0.3, stiffness grows: sigma = 1
    assert (u.energy_before, u.energy, u.phi, u.sigma) == (1.0, pytest.approx(1.2), 1.0, 1.0)
    assert u.state == pytest.approx(math.sqrt(2 * 1.2))  # z = sqrt(2 T) (Eq. 9)
    u = tank.book(0.0, -0.2)  # stiffness drops below the ceiling: sigma = phi = 1, energy returns
    assert u.energy == pytest.approx(1.4) and u.sigma == 1.0
    u = tank.book(0.5, 0.0)
    assert u.energy == pytest.approx(1.9)
    u = tank.book(0.5, -0.3)  # at/above the ceiling: phi = 0, sigma = phi = 0 -> nothing stored
    assert (u.phi, u.sigma, u.energy) == (0.0, 0.0, pytest.approx(1.9))
    u = tank.book(0.5, 0.4)  # above the ceiling a stiffness increase is still paid (sigma = 1)
    assert (u.phi, u.sigma, u.energy) == (0.0, 1.0, pytest.approx(1.5))
    assert tank.margin(0.0, 1.4) == pytest.approx(1.5 - 1.4 - 0.1)
    with pytest.raises(ValueError):
        tank.book(-1.0, 0.0)


def test_energy_integrals_eqs_58_59_66_67():
    e = np.array([0.01, -0.02, 0.03, 0.0, 0.0, 0.0])
    v = np.array([0.1, 0.0, -0.05, 0.0, 0.2, 0.0])
    D = np.array([30.0, 30.0, 30.0, 6.0, 6.0, 6.0])
    alpha = 0.4
    w = v - alpha * e
    assert damping_energy(D, v, e, alpha, 1e-3) == pytest.approx(0.5e-3 * np.sum(D * w * w))
    K0 = np.full(6, 250.0)
    K1 = K0 + np.array([100.0, 0.0, -50.0, 0.0, 0.0, 0.0])
    assert stiffness_energy(e, K1, K0) == pytest.approx(0.5 * (100 * 1e-4 - 50 * 9e-4))


def test_alpha_is_strictly_inside_the_bounds_and_v_is_positive():
    K = np.array([250.0, 250.0, 250.0, 10.0, 10.0, 10.0])
    D = 2 * np.sqrt(K)
    p = TankParameters(alpha_fraction=0.5, coriolis_bound=1.0)
    a = cartesian_alpha(K, D, 4.0, 0.1, p)
    bound = min(math.sqrt(10 / 4.0), 2 * 10 / D.max(), D.min() / (2 * (4.0 + 0.1)))
    assert a == pytest.approx(0.5 * bound)
    M = np.diag([4.0, 3.0, 2.0, 0.5, 0.5, 0.3])
    rng = np.random.default_rng(1)
    for _ in range(200):  # V > 0 for x != 0 when alpha^2 M < K (Eq. 73-74)
        e, v = rng.normal(size=6), rng.normal(size=6)
        assert strict_lyapunov(M, K, e, v, a) > 0.0
    assert nullspace_alpha(10.0, 6.3, 0.5, 1.0, p) == pytest.approx(
        0.5 * min(math.sqrt(10 / 0.5), 2 * 10 / 6.3, 6.3 / (2 * (0.5 + 1.0)))
    )


def test_alpha_of_the_extremes_is_eq_53_of_the_gains():
    rng = np.random.default_rng(3)
    params = TankParameters()
    for _ in range(50):
        K, D = rng.uniform(1.0, 800.0, 6), rng.uniform(1.0, 80.0, 6)
        m_max, e = float(rng.uniform(0.5, 20.0)), float(rng.uniform(0.0, 0.3))
        extremes = (float(K.min()), float(D.min()), float(D.max()))
        assert cartesian_alpha_of_extremes(*extremes, m_max, e, params) == cartesian_alpha(
            K, D, m_max, e, params
        )
