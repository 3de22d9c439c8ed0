"""The teaching session's supervisor on the direct closed loop: what its node reads, where its
commands go, in the order the lockstep node chain delivers them.

The hardware publishes a state's EE pose before its joint state, so the supervisor's pose
callback for state ``k`` runs before the controllers have the joint state of ``k``:

- the classifier's label it reads is that of ``k - 1``; the classifier's event and the safety
  filter's ``~/state`` of ``k`` reach it after the pose of ``k``;
- what it sends is queued behind what is already queued: the impedance controller's and the
  person's joint state of ``k`` are, so a path, the controller's gains, an engage or a release
  take effect at ``k + 1``; the safety filter's nominal of ``k`` is not yet (the controller has
  not answered), so the filter's gains take effect at ``k``.

:class:`TeachSupervisorLink` runs between the impedance controller's stage and the safety
filter's (:data:`ORDER`) and keeps that timing, so both ways give the same run (tested).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from pandahrc.experiments.closed_loop import StageLink, set_stage_parameter
from pandahrc.plant.robot_state import RobotState
from pandahrc.plant.simulated_panda import SimulatedPanda
from pandahrc.ros.codecs import PoseSample
from pandahrc.ros.conventions import BASE_FRAME, pose_vectors
from pandahrc.stages.cbf_safety_filter import STATE_LABELS
from pandahrc.stages.contact_classifier import event_message, event_values
from pandahrc.stages.teach_supervisor import PoseInput, TeachCommands, TeachSupervisorStage

#: The safety filter's ``~/state`` layout as its topic labels it.
SAFETY_LABELS = [*STATE_LABELS, "h..."]


#: The node types in the order the direct loop steps them for the session.
ORDER = (
    "cartesian_impedance_controller",
    "teach_supervisor",
    "cbf_safety_filter",
    "contact_classifier",
    "human_operator",
)


class TeachSupervisorLink(StageLink):
    """The supervisor between the controller's and the safety filter's stage of a state."""

    def __init__(self, stage: TeachSupervisorStage) -> None:
        super().__init__(stage, commands=False)
        self.stage: TeachSupervisorStage = stage
        self._stages: Mapping[str, Any] = {}
        self._to_person: TeachCommands | None = None  # for the person: delivered with the next state

    def connect(self, stages: Mapping[str, Any]) -> None:
        for needed in ("cartesian_impedance_controller", "human_operator"):
            if needed not in stages:
                raise ValueError(f"teach_supervisor: --via direct needs the {needed} stage")
        self._stages = stages

    def step(self, state: RobotState, plant: SimulatedPanda, bus: dict[str, Any]) -> None:
        self._received(bus)  # the last answered state's event and ~/state row
        if self._to_person is not None:
            self._person(self._to_person)
        p, quat = pose_vectors(PoseSample(state.time_ns, BASE_FRAME, state.ee_position, state.ee_quaternion))
        out = self.stage.step(PoseInput(state.time_ns, p, quat, int(bus.get("classifier_state", 0))))
        self.stage.joint_state(state.time_ns, state.q)
        self._controllers(out)
        self._to_person = out
        bus["classifier_event"] = bus["safety_filter"] = None  # taken

    def finish(self, bus: dict[str, Any]) -> None:
        self._received(bus)

    def _received(self, bus: dict[str, Any]) -> None:
        classifier = self._stages.get("contact_classifier")
        event = bus.get("classifier_event")
        if classifier is not None and event is not None:
            self.stage.classifier_event(event_values(event, classifier.detector.params), event_message(event))
        filtered = bus.get("safety_filter")
        if filtered is not None:
            self.stage.safety_state(SAFETY_LABELS, [float(x) for x in filtered.state])

    def _controllers(self, out: TeachCommands) -> None:
        if out.reference is not None:
            ref = out.reference
            self._stages["cartesian_impedance_controller"].set_reference(
                list(ref.times_ns),
                [
                    pose_vectors(PoseSample(ns, BASE_FRAME, ps, ref.quaternion))
                    for ns, ps in zip(ref.times_ns, ref.positions, strict=True)
                ],
            )
        if out.gains is not None:
            targets = [("controller", "cartesian_impedance_controller")]
            if "cbf_safety_filter" in self._stages:
                targets.append(("safety_filter", "cbf_safety_filter"))
            for target, node_type in targets:
                # the parameter service sets one parameter at a time: each is accepted or refused
                reasons = [
                    set_stage_parameter(node_type, self._stages[node_type], name, list(value))
                    for name, value in (("stiffness", out.gains.stiffness), ("damping", out.gains.damping))
                ]
                self.stage.gains_result(out.gains.which, target, not any(reasons))

    def _person(self, out: TeachCommands) -> None:
        person = self._stages["human_operator"]
        if out.engage is not None and np.all(np.isfinite(out.engage)):
            person.engage(np.array(out.engage, dtype=float), displacement=False)
        if out.release:
            person.release()
