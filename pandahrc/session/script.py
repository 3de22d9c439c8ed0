"""The teaching session's script: what happens when, as a pure state machine (no rclpy).

:class:`TeachScript` is stepped once per robot state with the simulated time, the measured EE
pose and the contact classifier's state; it answers with :class:`Action` values that the
supervisor node turns into messages (a reference for the impedance controller, an engage or
release of the simulated person, new impedance gains). The phases:

1. ``TASK``: the robot follows its task trajectory (minimum-jerk segments through
   ``task_waypoints``, a flawed path that ends on the box rim). The first COLL of the
   classifier stops it: the reference is held at the measured pose (``HOLD``).
2. ``HOLD``: ``grab_delay`` s after the collision the person decides to step in: the script
   sends the first guidance way point (the hand acts after the person's reaction delay).
3. ``GUIDE``: when the classifier reports COOP the controller eases guidance (teaching gains:
   zero translational stiffness, light damping). Every way point is held ``hold`` s; a way
   point with ``aim`` is corrected by sight: the remaining peg-tip error to the hole axis is
   added to the hand target (at most ``max_corrections`` times, until within ``aim_tolerance``),
   judged once the EE is at rest (``rest_speed``; at most ``rest_wait`` s past the hold), and
   the correction is kept for the following way points. After the last way point the
   person lets go (``RELEASED``).
4. ``RELEASED``: ``settle`` s later the task gains return with the equilibrium at the measured
   pose (``DONE``). The demonstration is the EE pose stream from the first COOP to the release.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any, NamedTuple

import numpy as np

from pandahrc.operator.minimum_jerk import minimum_jerk

COLL = 1  # pandahrc.contact.state_machine.ContactState.COLL
COOP = 2  # pandahrc.contact.state_machine.ContactState.COOP


class Phase(IntEnum):
    TASK = 0
    HOLD = 1
    GUIDE = 2
    RELEASED = 3
    DONE = 4


@dataclass(frozen=True)
class Waypoint:
    """A hand target of the person (TCP position, base frame [m]) held ``hold`` s."""

    position: np.ndarray
    hold: float
    aim: bool = False  # correct by sight toward the hole axis before moving on

    @classmethod
    def from_mapping(cls, spec: dict[str, Any]) -> Waypoint:
        p = np.asarray(spec["position"], dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"way point position must be 3 finite numbers, got {spec['position']!r}")
        hold = float(spec["hold"])
        if not hold > 0:
            raise ValueError(f"way point hold must be > 0 s, got {hold}")
        return cls(p, hold, bool(spec.get("aim", False)))


@dataclass(frozen=True)
class TeachScriptSettings:
    task_waypoints: tuple[tuple[float, np.ndarray], ...]  # (arrival time [s], TCP position [m])
    guidance: tuple[Waypoint, ...]
    hole_axis: np.ndarray  # (2,) x, y of the hole centre [m]
    tip_offset: float  # peg tip below the TCP along the hand z axis [m]
    grab_delay: float = 0.6  # s from the collision label to the person's decision
    aim_tolerance: float = 1e-3  # m
    max_corrections: int = 3
    settle: float = 0.8  # s after the release before the task gains return
    guidance_timeout: float = 3.0  # s after the grab decision without COOP: the script gives up
    rest_speed: float = 5e-3  # m/s: the person judges the peg by sight only once it is at rest
    rest_wait: float = 2.0  # s: at most this long past ``hold`` waiting for rest, then move on

    @classmethod
    def from_mapping(cls, spec: dict[str, Any], hole_axis: Any, tip_offset: float) -> TeachScriptSettings:
        task = tuple((float(w["t"]), np.asarray(w["position"], dtype=float)) for w in spec["task"])
        if len(task) < 1 or any(b[0] <= a[0] for a, b in zip(task, task[1:], strict=False)):
            raise ValueError("task way points need increasing times")
        guidance = tuple(Waypoint.from_mapping(w) for w in spec["guidance"])
        if not guidance:
            raise ValueError("the guidance needs at least one way point")
        return cls(
            task_waypoints=task,
            guidance=guidance,
            hole_axis=np.asarray(hole_axis, dtype=float)[:2],
            tip_offset=float(tip_offset),
            grab_delay=float(spec.get("grab_delay", 0.6)),
            aim_tolerance=float(spec.get("aim_tolerance", 1e-3)),
            max_corrections=int(spec.get("max_corrections", 3)),
            settle=float(spec.get("settle", 0.8)),
            guidance_timeout=float(spec.get("guidance_timeout", 3.0)),
            rest_speed=float(spec.get("rest_speed", 5e-3)),
            rest_wait=float(spec.get("rest_wait", 2.0)),
        )


class Action(NamedTuple):
    """What the supervisor must do now.

    ``kind``: ``hold`` (reference = ``position``/``orientation``), ``engage`` (person's hand target
    ``position``), ``release`` (the person lets go), ``teach_gains`` / ``task_gains`` (switch the
    impedance gains; ``task_gains`` with the equilibrium at ``position``/``orientation``).
    """

    kind: str
    position: np.ndarray | None = None
    orientation: np.ndarray | None = None


@dataclass
class ScriptLog:
    """Times of the script's events [s, sim time]; None = did not happen."""

    collision_at: float | None = None
    grab_decision_at: float | None = None
    cooperation_at: float | None = None
    release_at: float | None = None
    done_at: float | None = None
    corrections: list[float] = field(default_factory=list)  # tip error [m] at each correction
    phases: list[tuple[float, str]] = field(default_factory=list)  # (t, phase entered) after TASK
    gave_up: str | None = None


class TeachScript:
    """Steps the session (see the module docstring). Real-time safe (no allocation beyond actions)."""

    def __init__(self, settings: TeachScriptSettings) -> None:
        self.s = settings
        self.phase = Phase.TASK
        self.log = ScriptLog()
        self._index = 0  # current guidance way point
        self._since = 0.0  # when the current way point was sent
        self._offset = np.zeros(3)  # by-sight correction carried to later way points
        self._corrections_here = 0
        self._released_at: float | None = None
        self._last: tuple[float, np.ndarray] | None = None
        self._speed = 0.0  # EE speed, first-order filtered (10 ms) [m/s]

    def _enter(self, phase: Phase, t: float) -> None:
        self.phase = phase
        self.log.phases.append((t, phase.name))

    def task_reference(self, start: np.ndarray, t_start: float) -> list[tuple[float, np.ndarray]]:
        """The task trajectory sampled every 10 ms: minimum-jerk segments through the way points."""
        out: list[tuple[float, np.ndarray]] = []
        t_prev, p_prev = t_start, np.asarray(start, dtype=float)
        for t_next, p_next in self.s.task_waypoints:
            n = max(2, int(round((t_next - t_prev) / 0.01)))
            for k in range(1, n + 1):
                dt = k / n * (t_next - t_prev)
                out.append((t_prev + dt, minimum_jerk(p_prev, p_next, t_next - t_prev, dt)[0]))
            t_prev, p_prev = t_next, p_next
        return out

    def tip_error(self, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """Hole axis minus peg tip, in x and y [m] (z = 0)."""
        tip = position + self.s.tip_offset * rotation[:, 2]  # hand z points along the insertion
        e = np.zeros(3)
        e[:2] = self.s.hole_axis - tip[:2]
        return e

    def _target(self) -> np.ndarray:
        return self.s.guidance[self._index].position + self._offset

    def step(
        self, t: float, position: np.ndarray, rotation: np.ndarray, orientation: np.ndarray, contact: int
    ) -> list[Action]:
        """One robot state: ``position`` (3,) TCP [m], ``rotation`` 3x3, ``orientation`` [x, y, z, w]."""
        actions: list[Action] = []
        if self._last is not None and t > self._last[0]:
            v = float(np.linalg.norm(position - self._last[1])) / (t - self._last[0])
            a = min(1.0, (t - self._last[0]) / 0.01)
            self._speed += a * (v - self._speed)
        self._last = (t, position.copy())
        if self.phase == Phase.TASK:
            if contact == COLL:
                self.log.collision_at = t
                self._enter(Phase.HOLD, t)
                actions.append(Action("hold", position.copy(), orientation.copy()))
        elif self.phase == Phase.HOLD:
            assert self.log.collision_at is not None
            if t >= self.log.collision_at + self.s.grab_delay:
                self.log.grab_decision_at = t
                self._enter(Phase.GUIDE, t)
                self._index, self._since = 0, t
                actions.append(Action("engage", self._target()))
        elif self.phase == Phase.GUIDE:
            actions.extend(self._guide(t, position, rotation, contact))
        elif self.phase == Phase.RELEASED:
            assert self._released_at is not None
            if t >= self._released_at + self.s.settle:
                self.log.done_at = t
                self._enter(Phase.DONE, t)
                actions.append(Action("task_gains", position.copy(), orientation.copy()))
        return actions

    def _guide(self, t: float, position: np.ndarray, rotation: np.ndarray, contact: int) -> list[Action]:
        actions: list[Action] = []
        if self.log.cooperation_at is None:
            if contact == COOP:
                self.log.cooperation_at = t
                actions.append(Action("teach_gains"))
            elif t > (self.log.grab_decision_at or t) + self.s.guidance_timeout:
                self.log.gave_up = "no cooperation label within guidance_timeout"
                self._released_at = t
                self._enter(Phase.RELEASED, t)
                return [Action("release")]
        wp = self.s.guidance[self._index]
        if t < self._since + wp.hold:
            return actions
        if wp.aim and self._corrections_here < self.s.max_corrections:
            if self._speed > self.s.rest_speed and t < self._since + wp.hold + self.s.rest_wait:
                return actions  # judged only at rest
            e = self.tip_error(position, rotation)
            if float(np.linalg.norm(e)) > self.s.aim_tolerance:
                self._corrections_here += 1
                self.log.corrections.append(float(np.linalg.norm(e)))
                self._offset = self._offset + e
                self._since = t
                actions.append(Action("engage", self._target()))
                return actions
        if self._index + 1 < len(self.s.guidance):
            self._index += 1
            self._corrections_here = 0
            self._since = t
            actions.append(Action("engage", self._target()))
        else:
            self._released_at = t
            self.log.release_at = t
            self._enter(Phase.RELEASED, t)
            actions.append(Action("release"))
        return actions
