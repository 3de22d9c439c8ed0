"""The force estimate of a held robot against the ground truth, on the direct closed loop.

Per configuration the robot is held still by its joint velocity controller (a zero velocity
command answering every state, :class:`HoldStill`) for ``hold`` s in free space (``static``:
nothing touches the robot, the estimate is its error), then ``hold`` s more under a known push
on the hand (``push``, applied from the first state of that phase on). The figure per phase is
the mean over its settled second half of ``|f_ext_hat - f_true|`` [N]: the estimated external
force (``O_F_ext_hat_K`` from the momentum observer, thesis Sec. 2.4, in the force-on-the-robot
sign) against the applied ground truth.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pandahrc.experiments.closed_loop import StageLink, run_closed_loop
from pandahrc.plant.robot_state import RobotState
from pandahrc.plant.simulated_panda import DT, DT_NS, SimulatedPanda

#: held configurations (the Panda's ready pose and Paper I's start poses) [rad]
CONFIGURATIONS = {
    "ready": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
    "paper1_pair3": [0.3, -0.50, -0.3, -2.00, 0.2, 1.80, 0.50],
    "paper1_pair4": [-0.5, -0.90, 0.4, -2.60, -0.3, 1.90, 0.00],
    "stretched": [0.0, 0.3, 0.0, -1.2, 0.0, 1.5, 0.785],
}
PUSH = (0.0, 0.0, -10.0)  # N on the hand, base frame
PHASES = ("static", "push")


class HoldStill(StageLink):
    """Answers every state with a zero joint velocity command (the robot's own velocity
    controller holds it)."""

    def __init__(self) -> None:
        super().__init__(None, commands=True)
        self._zero = np.zeros(7)

    def step(self, state: RobotState, plant: SimulatedPanda, bus: dict[str, Any]) -> None:
        plant.submit("velocity", self._zero, state.time_ns)


def hold_error(q0: list[float], sensing: str, seed: int, hold: float = 0.8) -> dict[str, float]:
    """Mean force-estimate error [N] of the robot held at ``q0``, per phase of :data:`PHASES`."""
    n = int(round(hold / DT))
    errors: dict[str, list[float]] = {phase: [] for phase in PHASES}
    push = np.array([*PUSH, 0.0, 0.0, 0.0])
    none = np.zeros(6)
    start = (n - 0.5) * DT  # the push answers the states from n on (half a cycle: no rounding edge)

    def observe(state: RobotState) -> None:
        k = state.time_ns // DT_NS - 1  # the cycle that stepped to this state
        if k % n >= n // 2:  # settled
            error = np.linalg.norm(state.wrench_ext_hat[:3] - state.gt_applied_wrench[:3])
            errors[PHASES[k // n]].append(float(error))

    hardware = {"q0": list(q0), "seed": int(seed), "sensing": sensing, "clock_mode": "lockstep"}
    run_closed_loop(
        hardware,
        [],
        len(PHASES) * n * DT,
        wrench=lambda t: push if t >= start else none,
        inputs=[HoldStill()],
        series=(),
        observe=observe,
    )
    return {phase: float(np.mean(errors[phase])) for phase in PHASES}


def estimate_error(sensing: str, seed: int, hold: float = 0.8) -> dict[str, dict[str, float]]:
    """:func:`hold_error` per configuration of :data:`CONFIGURATIONS` [N]."""
    return {name: hold_error(q0, sensing, seed, hold) for name, q0 in CONFIGURATIONS.items()}
