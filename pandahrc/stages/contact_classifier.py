"""The contact classifier's cycle: Paper II detection and classification from embedded sensors.

Per state (stamp ``t``) for which both inputs have arrived: the estimated external wrench at
the EE as the robot reports it (base frame, libfranka's sign: robot on environment), flipped to
the wrench ON the robot, and the joint state ``(q, dq)``, giving the EE linear velocity
``(J(q) dq)[:3]``; then one :meth:`~pandahrc.contact.detector.ContactDetector.step`: the
sliding DFT band amplitude (Paper II Eq. 4), Algorithm 1's state machine and, on a new contact,
Algorithm 2's label (Eqs. 5-6, or the robust mode). Nothing of the ground truth.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from dataclasses import fields
from typing import Any, NamedTuple

import numpy as np

from pandahrc.contact.detector import ContactDetector
from pandahrc.contact.parameters import ContactParameters
from pandahrc.contact.state_machine import ContactEvent, ContactState
from pandahrc.model.dynamics import RobotModel
from pandahrc.ros.conventions import libfranka_sign
from pandahrc.stages.base import Stage

#: node parameter name -> ContactParameters field, where they differ
_FIELD = {"sample_period": "h"}
_FIELDS = {f.name for f in fields(ContactParameters)}


def parameters_from(values: Mapping[str, Any]) -> ContactParameters:
    """Cross-checked detector parameters from the node's parameter values (names the detector
    does not know, e.g. ``transport``, are not its; ``ValueError`` with every reason)."""
    typed: dict[str, Any] = {}
    for name, value in values.items():
        field = _FIELD.get(name, name)
        if field not in _FIELDS:
            continue
        typed[field] = int(value) if field == "N" else str(value) if field == "mode" else float(value)
    return ContactParameters(**typed).checked()


class ClassifierInput(NamedTuple):
    """What the node's two subscriptions carry for one stamp."""

    stamp_ns: int
    wrench: np.ndarray  # (6,) estimated EE wrench, base frame, libfranka sign (robot on environment) [N; Nm]
    q: np.ndarray  # (7,) rad
    dq: np.ndarray  # (7,) rad/s


class ClassifierOutput(NamedTuple):
    """What the node publishes for the stamp: ``~/state``, ``~/spectrum`` and maybe ``~/event``."""

    stamp_ns: int
    state: ContactState
    spectrum: np.ndarray  # (3,) band amplitude F_w per axis [N]
    event: ContactEvent | None
    force: np.ndarray  # (3,) the detector's force ON the robot [N]
    velocity: np.ndarray  # (3,) the detector's EE velocity [m/s]
    moment: np.ndarray  # (3,) the detector's moment ON the robot about the TCP [Nm]


class ContactClassifierStage(Stage[ClassifierInput, ClassifierOutput]):
    """One detector step per paired stamp; keeps the step count and the latest events."""

    def __init__(self, values: Mapping[str, Any], model: RobotModel | None = None) -> None:
        self.model = model or RobotModel()
        self.detector = ContactDetector(parameters_from(values))
        self._values: dict[str, Any] = dict(values)
        self.last_ns = -1  # stamp of the latest step
        self.first_ns: int | None = None  # stamp of the first step
        self.steps = 0
        self.events: deque[ContactEvent] = deque(maxlen=100)

    @property
    def params(self) -> ContactParameters:
        return self.detector.params

    def configure(self, values: Mapping[str, Any]) -> None:
        merged = {**self._values, **values}
        params = parameters_from(merged)  # ValueError: refused with the reasons, nothing changed
        self.detector.set_parameters(params)
        self._values = merged

    def reset(self) -> None:
        """Back to FREE with an empty window (the node's ``~/reset``)."""
        self.detector.reset()

    def step(self, inputs: ClassifierInput) -> ClassifierOutput:
        on_robot = libfranka_sign(inputs.wrench)
        velocity = (self.model.jacobian(inputs.q) @ inputs.dq)[:3]
        force, moment = on_robot[:3], on_robot[3:]
        out = self.detector.step(inputs.stamp_ns, force, velocity, moment)
        self.last_ns = inputs.stamp_ns
        if self.first_ns is None:
            self.first_ns = inputs.stamp_ns
        self.steps += 1
        if out.event is not None:
            self.events.append(out.event)
        return ClassifierOutput(inputs.stamp_ns, out.state, out.spectrum, out.event, force, velocity, moment)
