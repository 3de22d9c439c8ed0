"""The teaching session supervisor's cycle: the script on every EE pose, and what it must send.

Per EE pose (stamp ``t``, TCP position and unit quaternion) with the contact classifier's newest
state, :meth:`TeachSupervisorStage.step` runs :class:`~pandahrc.session.script.TeachScript` and
answers with :class:`TeachCommands`: a reference for the impedance controller (on the first
pose the whole task trajectory, later one held pose), the impedance gains to set on the
controller and on the safety filter, the person's hand target, or the person's release. The
stage also keeps the session's log (:class:`~pandahrc.session.log.SessionLog`): the
demonstration (EE poses from the cooperation label to the release, and ``q`` at its first
sample), the classifier's events and the safety filter's ``~/state`` rows it is handed.

The node turns the commands into messages and service calls; the direct closed loop hands them
to the other stages. Either way they take effect at the next state (in lockstep the controller
has already answered the state the supervisor reacts to).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from pandahrc.control.orientation import matrix_from_quat
from pandahrc.ros.yaml_values import load_yaml
from pandahrc.session.log import SessionLog
from pandahrc.session.script import TeachScript, TeachScriptSettings
from pandahrc.stages.base import Stage


class PoseInput(NamedTuple):
    """One EE pose of the robot state and the newest contact label received before it."""

    stamp_ns: int
    position: np.ndarray  # (3,) TCP [m], base frame
    quaternion: np.ndarray  # (4,) unit [x, y, z, w]
    contact: int  # the classifier's state (0 FREE, 1 COLL, 2 COOP)


class Reference(NamedTuple):
    """A reference path for the impedance controller: pose ``i`` holds from ``times_ns[i]``."""

    times_ns: tuple[int, ...]
    positions: tuple[np.ndarray, ...]  # (3,) each [m]
    quaternion: np.ndarray  # (4,) one orientation for every pose


class Gains(NamedTuple):
    """Impedance gains for the controller and the safety filter (its nominal must match)."""

    which: str  # teach | task
    stiffness: tuple[float, ...]  # (6,)
    damping: tuple[float, ...]  # (6,)


class TeachCommands(NamedTuple):
    """What the supervisor sends after one pose (each ``None``/``False`` when there is nothing)."""

    stamp_ns: int
    reference: Reference | None = None
    gains: Gains | None = None
    engage: np.ndarray | None = None  # (3,) the person's hand target, base frame [m]
    release: bool = False


class TeachSupervisorStage(Stage[PoseInput, TeachCommands]):
    """The session script, its log and its gains; one ``step`` per EE pose."""

    def __init__(self, values: Mapping[str, Any]) -> None:
        self.log = SessionLog()
        self.t = 0.0  # sim time of the newest pose [s]
        self._started = False
        self._demo_stamp_ns: int | None = None  # the first demonstration sample, waiting for its q
        self.configure(values)

    def configure(self, values: Mapping[str, Any]) -> None:
        """Read the script and the gains (the node's parameters are read-only: once)."""
        if not values["script"]:
            raise ValueError("parameter 'script' (the session script YAML) is required")
        settings = TeachScriptSettings.from_mapping(
            load_yaml(values["script"]), values["hole_axis"], float(values["tip_offset"])
        )
        self.script = TeachScript(settings)
        self._gains = {
            "task": (_six(values["task_stiffness"]), _six(values["task_damping"])),
            "teach": (_six(values["teach_stiffness"]), _six(values["teach_damping"])),
        }

    def step(self, inputs: PoseInput) -> TeachCommands:
        p, quat = inputs.position, inputs.quaternion
        t = self.t = inputs.stamp_ns * 1e-9
        reference: Reference | None = None
        if not self._started:
            self._started = True
            samples = self.script.task_reference(p, t)
            reference = _reference([ts for ts, _ in samples], [ps for _, ps in samples], quat)
        gains: Gains | None = None
        engage: np.ndarray | None = None
        release = False
        for action in self.script.step(t, p, matrix_from_quat(quat), quat, int(inputs.contact)):
            if action.kind in ("hold", "task_gains"):
                assert action.position is not None and action.orientation is not None
                reference = _reference([t], [action.position], action.orientation)
                if action.kind == "task_gains":
                    gains = self.gains("task")
            elif action.kind == "teach_gains":
                gains = self.gains("teach")
            elif action.kind == "engage":
                engage = action.position
            elif action.kind == "release":
                release = True
        log = self.script.log
        if log.cooperation_at is not None and log.release_at is None:  # the demonstration
            if not self.log.demo_t:
                self._demo_stamp_ns = inputs.stamp_ns
            self.log.demo_t.append(t)
            self.log.demo_p.append(np.array(p, dtype=float))
            self.log.demo_quat.append(np.array(quat, dtype=float))
        return TeachCommands(inputs.stamp_ns, reference, gains, engage, release)

    def gains(self, which: str) -> Gains:
        K, D = self._gains[which]
        return Gains(which, K, D)

    # -- what the session logs besides the script ------------------------------------------
    def joint_state(self, stamp_ns: int, q: np.ndarray) -> None:
        """``q`` of a state: kept as the demonstration's start when it has its first sample's stamp."""
        if self._demo_stamp_ns is not None and stamp_ns == self._demo_stamp_ns:
            self.log.demo_q0 = np.array(q, dtype=float)
            self._demo_stamp_ns = None

    def classifier_event(self, values: Mapping[str, str], message: str) -> None:
        """A classifier event (its DiagnosticStatus key-values), received after the newest pose."""
        entry = dict(values)
        entry["message"] = message
        entry["received_at"] = f"{self.t:.4f}"
        self.log.events.append(entry)

    def safety_state(self, labels: Sequence[str], row: Sequence[float]) -> None:
        """One ``~/state`` row of the safety filter (``labels``: its layout), at the newest pose."""
        if not self.log.safety_labels and labels:
            self.log.safety_labels = list(labels)
        rows = self.log.safety_rows
        if rows and rows[-1][0] == self.t:
            return  # the row of a state sent again (a lockstep resend): already kept
        rows.append([self.t, *row])

    def gains_result(self, which: str, target: str, accepted: bool) -> None:
        """Whether ``target`` (controller | safety_filter) took the ``which`` gains."""
        self.log.gain_changes.append((self.t, f"{which}:{target}", accepted))


def _six(values: Sequence[float]) -> tuple[float, ...]:
    return tuple(float(x) for x in values)


def _reference(times: Sequence[float], positions: Sequence[np.ndarray], quaternion: np.ndarray) -> Reference:
    return Reference(
        tuple(int(round(ts * 1e9)) for ts in times),
        tuple(np.array(p, dtype=float) for p in positions),
        np.array(quaternion, dtype=float),
    )
