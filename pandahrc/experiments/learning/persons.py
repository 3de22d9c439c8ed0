"""The scripted inputs of Paper III's tasks: the demonstrating person and the snap-fit detent.

Both are experiment input stages (:class:`~pandahrc.experiments.input_node.StateWithPose` in,
:class:`~pandahrc.stages.human_operator.AppliedWrench` on ``panda_hand`` out): on the direct
closed loop they answer every state as they are, through the nodes inside
:class:`~pandahrc.experiments.input_node.WrenchInputNode`.

:class:`DemonstratorStage` is the person of a kinesthetic demonstration (Paper III Sec. 4.1):
a :class:`~pandahrc.operator.HumanOperator` holds ``panda_hand`` and moves it by minimum-jerk
hand motions through the task's way points (``demonstration.waypoints``, targets of the peg
tip). The person works by sight: after each move, once the peg has come to rest, the remaining
tip error is added to the next hand intent (a corrective sub-move) until it is within the way
point's tolerance. All imperfections (reaction delay, tremor, arm impedance, grasp transient)
are drawn from the task's operator profile, and per sub-move an aiming error perpendicular to
the move (``aim_error`` x its length) and an overshoot along it (``U(0, overshoot)``), all with
the seeded generator, so a seed repeats the demonstration. (The profile's own
``direction_error`` and ``overshoot`` are 0 in the task files: on a re-targeted move
:class:`HumanOperator` applies them to the whole displacement since the grip onset, not to the
corrective sub-move.) A move is over when the person's hand target has reached the aimed point
and the peg is at rest; after the last way point the person lets go and the demonstration ends
``hold_after`` s after the release.

:class:`DetentStage` is the snap-fit switch's detent
(:meth:`~pandahrc.experiments.learning.tasks.SnapFitFixture.detent`): the tabs' push-back on the
hand until the switch clicks. The demonstrating person of a snap-fit task feels it too.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from pandahrc.experiments.input_node import StateWithPose
from pandahrc.experiments.learning.tasks import SnapFitFixture, Task
from pandahrc.learning.demonstration_bag import DemonstrationError
from pandahrc.model.dynamics import RobotModel
from pandahrc.operator import HumanOperator, OperatorProfile, Span, body_pose, load_profiles
from pandahrc.stages.base import Stage
from pandahrc.stages.human_operator import AppliedWrench

BODY = "panda_hand"
MIN_MOVE_TIME = 0.3  # s after the hand starts before the person looks for the end of a move
HAND_ARRIVED = 3e-4  # m, hand target this close to the aimed point: the move is over (tremor ~5e-5 m)


def demonstrator_profile(spec: Mapping[str, Any]) -> OperatorProfile:
    """The demonstrating person from the task's ``demonstration.operator`` block.

    Either a full set of profile traits (validated by :meth:`OperatorProfile.from_mapping`), or
    ``base: <profile name>`` of ``config/operators/profiles.yaml`` plus the traits to change.
    """
    spec = dict(spec)
    if "base" not in spec:
        return OperatorProfile.from_mapping({"name": "demonstrator", **spec})
    base = load_profiles()[str(spec.pop("base"))]
    changes: dict[str, Any] = {"name": "demonstrator"}
    for key, raw in spec.items():
        if not hasattr(base, key):
            raise DemonstrationError(f"demonstration.operator: unknown trait {key!r}")
        current = getattr(base, key)
        if isinstance(current, Span):
            pair = [raw, raw] if isinstance(raw, (int, float)) else list(raw)
            changes[key] = Span(float(pair[0]), float(pair[1]))
        elif isinstance(current, tuple):
            changes[key] = tuple(float(v) for v in raw)
        else:
            changes[key] = type(current)(raw)
    return dataclasses.replace(base, **changes)


def aimed(move: np.ndarray, aim_error: float, overshoot: float, rng: np.random.Generator) -> np.ndarray:
    """The move a person makes for the wanted ``move``: ``(1 + o) move + e_perp``.

    ``o ~ U(0, overshoot)`` (overshoot along the move, corrected by the next sub-move) and
    ``e_perp`` a perpendicular aiming error of std ``aim_error |move|``.
    """
    n = float(np.linalg.norm(move))
    if n == 0.0:
        return move
    u = move / n
    e = rng.normal(0.0, aim_error * n, size=3) if aim_error > 0.0 else np.zeros(3)
    o = rng.uniform(0.0, overshoot) if overshoot > 0.0 else 0.0
    return (1.0 + o) * move + (e - (e @ u) * u)


def _pose(inputs: StateWithPose) -> tuple[np.ndarray, np.ndarray]:
    if inputs.ee_quaternion is None:
        raise ValueError("a task's input reads the EE orientation (StateWithPose.ee_quaternion)")
    return inputs.ee_position, inputs.ee_quaternion


class _NoParameters:
    def configure(self, values: Mapping[str, Any]) -> None:
        if values:
            raise ValueError(f"{type(self).__name__} takes no parameters, got {sorted(values)}")


class DetentStage(_NoParameters, Stage[StateWithPose, AppliedWrench]):
    """The snap-fit detent's wrench on the hand at every state (zero once clicked)."""

    body = BODY

    def __init__(self, task: Task) -> None:
        fixture = task.fixture()
        if not isinstance(fixture, SnapFitFixture):
            raise ValueError(f"task {task.name!r} ({task.kind}) has no detent")
        self.fixture = fixture

    def step(self, inputs: StateWithPose) -> AppliedWrench:
        p, q = _pose(inputs)
        w = self.fixture.detent(inputs.stamp_ns * 1e-9, p, q)
        wrench = np.zeros(6) if w is None else np.concatenate([w.force, w.torque])
        return AppliedWrench(inputs.stamp_ns, BODY, wrench, 0.0)


class DemonstratorStage(_NoParameters, Stage[StateWithPose, AppliedWrench]):
    """The person leading the compliant robot through a task's way points (see the module doc)."""

    body = BODY

    def __init__(
        self,
        task: Task,
        seed: int,
        model: RobotModel | None = None,
        log: Callable[[str], None] | None = None,
    ) -> None:
        demo = task.demonstration
        if not demo.get("waypoints"):
            raise DemonstrationError(f"task {task.name!r} has no demonstration.waypoints")
        self.task = task
        self.model = model or RobotModel()
        self.rng = np.random.default_rng(seed)
        self.profile = demonstrator_profile(demo.get("operator") or {})
        self.grip = np.asarray(demo.get("grip_point", [0.0, 0.0, 0.05]), dtype=float)
        self.operator = HumanOperator(self.profile, self.rng, body=BODY, point_in_body=self.grip)
        self.waypoints = [
            (np.asarray(w["tip"], dtype=float), w.get("tolerance"), int(w.get("max_corrections", 4)))
            for w in demo["waypoints"]
        ]
        self.start_delay = float(demo.get("start_delay", 0.3))
        self.settle_speed = float(demo.get("settle_speed", 0.003))
        self.settle_time = float(demo.get("settle_time", 0.2))
        self.hold_after = float(demo.get("hold_after", 1.0))
        self.aim_error = float(demo.get("aim_error", 0.0))
        self.overshoot = float(demo.get("overshoot", 0.0))
        fixture = task.fixture()
        self.detent = fixture if isinstance(fixture, SnapFitFixture) else None
        self.log = log
        self.corrections = 0
        self.wp_index = 0
        self._corrections_here = 0
        self.phase = "wait"  # wait -> move (re-targeted per sub-move) -> done
        self._move_started = np.inf
        self._intent = np.zeros(3)
        overshooting = self.profile.overshoot.hi > 0.0
        self._longest_move = self.profile.move_duration.hi * (1.5 if overshooting else 1.0) + 0.5
        self._still_since: float | None = None
        self.end_time: float | None = None  # s, set on the release

    def finished(self, t: float) -> bool:
        """The demonstration is over at ``t`` (``hold_after`` s after the release)."""
        return self.end_time is not None and t >= self.end_time

    def step(self, inputs: StateWithPose) -> AppliedWrench:
        t = inputs.stamp_ns * 1e-9
        q, dq = inputs.q, inputs.dq
        ee_p, ee_q = _pose(inputs)
        op = self.operator
        dyn = self.model.compute(q, dq)
        pose = body_pose(self.model, q, dq, BODY)
        grip_now, _ = pose.point(self.grip)
        tip, _ = self.task.hole.tip_at(ee_p, ee_q)
        # -- the person's decisions (by sight, with the peg at rest) --
        speed = float(np.linalg.norm(dyn.J[:3] @ dq))
        if speed < self.settle_speed:
            self._still_since = self._still_since if self._still_since is not None else t
        else:
            self._still_since = None
        at_rest = self._still_since is not None and t - self._still_since >= self.settle_time
        # the person's own hand has arrived where it aimed (or the longest move is surely over)
        hand_done = bool(np.linalg.norm(op.last.hand_target - self._intent) < HAND_ARRIVED) or (
            t >= self._move_started + self._longest_move
        )
        target, tol, max_corr = self.waypoints[self.wp_index]
        if self.phase == "wait" and t >= self.start_delay:
            self._intent = grip_now + aimed(target - tip, self.aim_error, self.overshoot, self.rng)
            self._move_started = op.engage(t, self._intent)
            self.phase = "move"
        elif self.phase == "move" and t >= self._move_started + MIN_MOVE_TIME and at_rest and hand_done:
            error: np.ndarray | None = target - tip
            if self.log is not None:
                err_mm = np.round((target - tip) * 1e3, 2).tolist()
                self.log(f"t={t:.3f} way point {self.wp_index + 1}: tip error {err_mm} mm")
            if (
                tol is not None
                and np.linalg.norm(target - tip) > float(tol)
                and self._corrections_here < max_corr
            ):
                self.corrections += 1
                self._corrections_here += 1
            elif self.wp_index + 1 < len(self.waypoints):
                self.wp_index += 1
                self._corrections_here = 0
                error = self.waypoints[self.wp_index][0] - tip
            else:
                end = op.release(t)
                self.end_time = (end if end is not None else t) + self.hold_after
                self.phase = "done"
                error = None
            if error is not None:
                self._intent = self._intent + aimed(error, self.aim_error, self.overshoot, self.rng)
                self._move_started = op.engage(t, self._intent)
        # -- the hand's wrench and the detent's (a snap-fit) on panda_hand --
        force, torque = op.wrench(t, None, pose)
        if self.detent is not None and inputs.stamp_ns > 0:
            extra = self.detent.detent(t, ee_p, ee_q)
            if extra is not None:
                force = force + extra.force
                torque = torque + extra.torque
        return AppliedWrench(inputs.stamp_ns, BODY, np.concatenate([force, torque]), float(op.last.grip))
