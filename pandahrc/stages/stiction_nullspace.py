"""Paper I's dual-mode controller's cycle: goal start, MPC hand-over, command.

Per joint state (stamp ``t``, ``q``, ``dq``, ``tau_J``) with the external torque on the robot
and the applied torque ``tau_J_d`` (``tau_J - g(q)`` without it): a pending goal starts a
motion to be reached ``duration`` s later; finished MPC solutions are offered to the
controller (installed at their start time); :class:`~pandahrc.stiction.dual_mode.DualModeController`
gives the command (Eq. 19 velocity in trajectory mode, Eq. 21 torque in lead-through,
Algorithm 1) and maybe a re-solve request, handed to the solver. ``solver = "worker"`` solves in
a background thread (the node's default: the 1 kHz stream never waits); ``"inline"`` solves at
once, so a lockstep run is the same bit for bit however long a solve takes.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

from pandahrc.model.dynamics import RobotModel
from pandahrc.stages.base import Stage
from pandahrc.stiction.bounds import JointBounds
from pandahrc.stiction.dual_mode import DualModeController, DualModeInputs, DualModeSettings, Mode
from pandahrc.stiction.initial_state import InitialState
from pandahrc.stiction.mpc import MpcSettings
from pandahrc.stiction.nullspace import NullSpaceSettings
from pandahrc.stiction.solver_worker import InlineSolver, SolverWorker

SOLVERS = ("worker", "inline")


class StictionInput(NamedTuple):
    """One state and what the controller reads besides it."""

    stamp_ns: int
    q: np.ndarray  # (7,) rad
    dq: np.ndarray  # (7,) rad/s
    tau_J: np.ndarray  # (7,) measured link-side torque [Nm]
    tau_ext: np.ndarray  # (7,) external torque ON the robot [Nm]
    tau_J_d: np.ndarray | None  # (7,) applied torque without gravity [Nm], None: tau_J - g(q)
    guidance: bool  # Algorithm 1 line 1: a person is guiding the robot


class StictionCommand(NamedTuple):
    """The command answering a state."""

    stamp_ns: int
    interface: str  # "velocity" (Eq. 19) or "torque" (Eq. 21)
    command: np.ndarray  # (7,) rad/s or Nm
    mode: Mode


def settings_from(values: Mapping[str, Any]) -> DualModeSettings:
    """The controller's settings from the node's parameter values (``ValueError`` if inconsistent)."""
    if not float(values["computation_delay"]) < float(values["metaperiod"]):
        raise ValueError("parameter 'computation_delay' must be smaller than 'metaperiod'")
    period = float(values["nullspace_period"])
    return DualModeSettings(
        mpc=MpcSettings(horizon=int(values["horizon"]), metaperiod=float(values["metaperiod"])),
        nullspace=NullSpaceSettings(
            alpha=float(values["alpha"]),
            sampling_period=int(values["nullspace_sampling_ms"]) * 1e-3,
            period=period if period > 0.0 else None,
        ),
        strategy=InitialState(str(values["strategy"])),
        computation_delay=float(values["computation_delay"]),
        bounds=JointBounds.from_limits(),
        velocity_interpolation=str(values["velocity_interpolation"]),
        blend_time=float(values["blend_time"]),
        velocity_limit_scale=float(values["velocity_limit_scale"]),
        nullspace_bound_floor=float(values["nullspace_bound_floor"]),
    )


class StictionNullspaceStage(Stage[StictionInput, StictionCommand]):
    """Dual-mode MPC with null-space motion and its solver, one ``step`` per state."""

    def __init__(
        self, values: Mapping[str, Any], solver: str = "worker", model: RobotModel | None = None
    ) -> None:
        if solver not in SOLVERS:
            raise ValueError(f"solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
        settings = settings_from(values)
        self.controller = DualModeController(settings)
        self.solver: InlineSolver | SolverWorker = (
            InlineSolver(settings.mpc) if solver == "inline" else SolverWorker(settings.mpc)
        )
        self.model = model or RobotModel()
        self._values: dict[str, Any] = dict(values)
        self._goal: np.ndarray | None = None
        self.q_last: np.ndarray | None = None
        self.refused: list[str] = []  # goals the controller refused at start (the node logs them)
        if len(values["goal"]):
            self.set_goal(np.asarray(values["goal"], dtype=float))

    def configure(self, values: Mapping[str, Any]) -> None:
        if "goal" in values and len(values["goal"]):
            self.set_goal(np.asarray(values["goal"], dtype=float))
        self._values = {**self._values, **values}

    def set_goal(self, goal: np.ndarray) -> None:
        """A joint goal started at the next state (``ValueError`` outside the joint bounds)."""
        b = self.controller.settings.bounds
        if np.any(goal < b.q_min) or np.any(goal > b.q_max):
            raise ValueError(f"goal {goal.round(4).tolist()} outside the joint bounds")
        self._goal = np.asarray(goal, dtype=float)

    def step(self, inputs: StictionInput) -> StictionCommand:
        t = inputs.stamp_ns * 1e-9
        q = inputs.q
        self.q_last = q
        if self._goal is not None:
            goal, self._goal = self._goal, None
            try:
                self.controller.set_goal(t, q, goal, t + float(self._values["duration"]))
            except ValueError as exc:
                self.refused.append(str(exc))
        for solution in self.solver.poll():
            self.controller.offer(solution)
        dyn = self.model.compute(q, inputs.dq)
        tau_applied = inputs.tau_J_d if inputs.tau_J_d is not None else inputs.tau_J - dyn.g
        out = self.controller.compute(
            DualModeInputs(t, q, inputs.dq, dyn.J, inputs.tau_ext, tau_applied, inputs.guidance)
        )
        if out.request is not None:
            self.solver.submit(out.request)
        return StictionCommand(inputs.stamp_ns, out.interface, out.command, out.mode)

    def close(self) -> None:
        self.solver.close()
