"""Paper IV Eqs. 48-51, 64-67: the compliance planner's step without a correction (``du = 0``, most
steps) gives the same numbers, bit for bit, as the per-axis interpretation with no axis active,
and books the tank the same way; a correction still varies K'."""

from __future__ import annotations

import numpy as np
import pytest

from pandahrc.safety.cartesian_variation import CartesianVariation, CompliancePlanner
from pandahrc.safety.energy_tank import EnergyTank
from pandahrc.safety.parameters import CartesianFilterParameters


def _planner(energy: float) -> CompliancePlanner:
    params = CartesianFilterParameters()
    tank = EnergyTank(params.tank)
    tank.energy = energy
    return CompliancePlanner(params, tank)


def _same(a: CartesianVariation, b: CartesianVariation) -> None:
    for name in ("stiffness", "damping", "stiffness_share", "residual"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.tobytes() == y.tobytes(), name  # bit for bit, signed zeros included
    assert (a.damping_energy, a.stiffness_energy, a.damping_raised, a.tank_short) == (
        b.damping_energy,
        b.stiffness_energy,
        b.damping_raised,
        b.tank_short,
    )
    assert tuple(a.tank) == tuple(b.tank)


# tank energies: normal, at the ceiling (phi = 0), just above the floor (a step can go short)
@pytest.mark.parametrize("energy", [2.0, 4.0, 0.1 + 1e-9])
def test_no_correction_is_the_per_axis_step_with_no_axis_active(energy):
    rng = np.random.default_rng(int(energy * 1000))
    fast, full = _planner(energy), _planner(energy)
    for i in range(300):
        error = rng.normal(scale=0.02, size=6)
        velocity = rng.normal(scale=0.1, size=6)
        if i % 7 == 0:
            error[rng.integers(6)] = 0.0  # an axis with nothing to represent a stiffness on
            velocity[rng.integers(6)] = -0.0
        alpha = float(rng.uniform(0.0, 2.0))
        du = np.zeros(6) if i % 2 else np.full(6, 1e-13)  # below the activity threshold
        a = fast.step(du, error, velocity, alpha)
        b = full._varied(du, np.zeros(6, dtype=bool), error, velocity, alpha)
        _same(a, b)
        assert fast.tank.energy == full.tank.energy
        assert fast.stiffness_prev.tobytes() == full.stiffness_prev.tobytes()
    assert np.array_equal(a.stiffness, fast.K) and np.array_equal(a.damping, fast.D)


def test_a_tank_at_its_floor_is_short_without_a_correction():
    planner = _planner(0.1)
    out = planner.step(np.zeros(6), np.zeros(6), np.full(6, 0.5), alpha=10.0)
    # E_D > 0 is stored, E_K = 0: the margin is positive and the tank grows
    assert not out.tank_short and out.tank.energy > 0.1
    planner.stiffness_prev = planner.K * 0.5  # K' rose since the last step: E_K > 0 is drawn
    out = planner.step(np.zeros(6), np.full(6, 0.5), np.zeros(6), alpha=0.0)
    assert out.stiffness_energy > 0.0 and out.tank_short and not out.damping_raised


def test_a_correction_varies_the_stiffness():
    planner = _planner(2.0)
    error = np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0])
    out = planner.step(np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0]), error, np.zeros(6), alpha=0.1)
    assert out.stiffness[0] == pytest.approx(planner.params.stiffness[0] + 100.0)  # dK = du / dxi
    assert np.array_equal(out.stiffness[1:], np.asarray(planner.params.stiffness[1:], dtype=float))
