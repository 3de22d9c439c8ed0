"""The held robot's force-estimate error on the direct closed loop: bit for bit the figures of
the plant stepped by hand with the same commands and the push from the first cycle of its phase
(a push one cycle off moves the settled means)."""

from __future__ import annotations

import numpy as np
import pytest

from pandahrc.experiments.sensing import CONFIGURATIONS, PHASES, PUSH, hold_error
from pandahrc.plant.simulated_panda import PlantConfig, SimulatedPanda


def by_hand(q0: list[float], sensing: str, seed: int, n: int) -> dict[str, float]:
    """Zero velocity commands, the push applied before the first cycle of its phase."""
    plant = SimulatedPanda(PlantConfig(q0=np.array(q0), seed=seed, sensing=sensing))
    out = {}
    for phase in PHASES:
        if phase == "push":
            plant.apply_wrench("panda_hand", PUSH)
        err = []
        for k in range(n):
            plant.submit("velocity", np.zeros(7))
            s = plant.step()
            if k >= n // 2:
                err.append(np.linalg.norm(s.wrench_ext_hat[:3] - s.gt_applied_wrench[:3]))
        out[phase] = float(np.mean(err))
    return out


@pytest.mark.parametrize(("config", "sensing"), [("ready", "ideal"), ("stretched", "panda_measured")])
def test_same_figures_as_the_plant_stepped_by_hand(config: str, sensing: str) -> None:
    q0 = CONFIGURATIONS[config]
    assert hold_error(q0, sensing, seed=4, hold=0.1) == by_hand(q0, sensing, 4, 100)


def test_unknown_profile_is_refused() -> None:
    with pytest.raises(ValueError, match="sensing"):
        hold_error(CONFIGURATIONS["ready"], "perfect", seed=0, hold=0.01)
