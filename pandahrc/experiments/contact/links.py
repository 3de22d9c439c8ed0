"""The contact experiment's pieces on the direct closed loop: what each reads of a state.

- :class:`ContactClassifierLink`: the ``contact_classifier`` node's subscriptions (the estimated
  EE wrench as its topic carries it, libfranka's sign, and the joint state);
- :class:`PersonLink`: the episode's person (:mod:`pandahrc.experiments.contact.input_node` is
  the same in the node chain), its wrench applied to the held body;
- :class:`ReflexLog`: the hardware node's reflex log (the stamp of each state the robot entered
  a reflex in), which the direct loop does not keep itself.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pandahrc.experiments.closed_loop import StageLink
from pandahrc.experiments.contact.operator import PegOperatorStage, PersonInput
from pandahrc.plant.robot_state import RobotMode, RobotState
from pandahrc.plant.simulated_panda import SimulatedPanda
from pandahrc.ros.conventions import libfranka_sign
from pandahrc.stages.contact_classifier import ClassifierInput, ContactClassifierStage


class ContactClassifierLink(StageLink):
    """Its label goes on the bus as ``~/state`` does (a controller reads it the next cycle)."""

    def __init__(self, values: Mapping[str, Any]) -> None:
        super().__init__(ContactClassifierStage(values), commands=False)

    def step(self, state: RobotState, plant: SimulatedPanda, bus: dict[str, Any]) -> None:
        inputs = ClassifierInput(state.time_ns, libfranka_sign(state.wrench_ext_hat), state.q, state.dq)
        out = self.stage.step(inputs)
        bus["classifier_state"] = int(out.state)
        bus["classifier_event"] = out.event  # ~/event when not None


class PersonLink(StageLink):
    """The person reads the state, the EE position and the ground-truth contact wrench."""

    def __init__(self, stage: PegOperatorStage) -> None:
        super().__init__(stage, commands=False)

    def step(self, state: RobotState, plant: SimulatedPanda, bus: dict[str, Any]) -> None:
        inputs = PersonInput(state.time_ns, state.q, state.dq, state.ee_position, state.gt_contact_wrench)
        out = self.stage.step(inputs)
        plant.apply_wrench(out.body, out.wrench[:3], out.wrench[3:])  # force on the robot


class ReflexLog(StageLink):
    """Stamps of the states the robot entered a reflex in [ns]."""

    def __init__(self) -> None:
        super().__init__(None, commands=False)
        self.entered: list[int] = []
        self._mode = RobotMode.IDLE

    def step(self, state: RobotState, plant: SimulatedPanda, bus: dict[str, Any]) -> None:
        if state.robot_mode == RobotMode.REFLEX and self._mode != RobotMode.REFLEX:
            self.entered.append(state.time_ns)
        self._mode = state.robot_mode
