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

from pandahrc.contact.classifier import ContactLabel
from pandahrc.contact.detector import ContactDetector
from pandahrc.contact.parameters import ContactParameters
from pandahrc.contact.state_machine import AXES, ContactEvent, ContactState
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


def event_message(e: ContactEvent) -> str:
    """The transition of an event, ``FROM->TO`` (the ``~/event`` message)."""
    return f"{e.previous.name}->{e.state.name}"


def event_values(e: ContactEvent, params: ContactParameters) -> dict[str, str]:
    """An event's key-values as ``~/event`` (DiagnosticStatus) carries them."""
    c = e.classification
    label = "none" if c is None else ("collision" if c.label == ContactLabel.COLLISION else "cooperation")
    values: dict[str, str] = {
        "from": e.previous.name,
        "to": e.state.name,
        "label": label,
        "directions": ",".join(a for a, on in zip(AXES, e.directions, strict=True) if on),
        "detection_time": f"{e.detection_time_ns * 1e-9:.6f}",
        "contact_time": f"{e.contact_time_ns * 1e-9:.6f}",
        "delay": f"{e.delay:.6f}",
        "mode": params.mode,
        "gamma": f"{params.gamma:g}",
    }
    for a, v in zip(AXES, e.spectrum, strict=True):
        values[f"spectrum_{a}"] = f"{v:.6g}"
    if c is not None and e.snapshot is not None:
        values.update(
            a1=str(c.a1).lower(),
            quotient_norm=f"{c.quotient_norm:.6g}",
            cos_opposition=f"{c.cos_opposition:.6g}",
            lever_arm=f"{c.lever_arm:.6g}",
            reason=c.reason,
            stop_rate=f"{c.stop_rate:.6g}",
        )
        snap = e.snapshot
        for name, vec in (
            ("force_rate", snap.force_rate),
            ("force_change", snap.force_change),
            ("velocity", snap.velocity),
        ):
            for a, v in zip(AXES, vec, strict=True):
                values[f"{name}_{a}"] = f"{v:.6g}"
    return values
