"""The scripted inputs of the safety experiments, as stages answering every state.

- :class:`GuidingOperator` (Paper IV Sec. 4): a person grabs ``body`` at ``engage_at`` and pulls
  it toward an intent position (the fragile object), letting go at ``release_at``
  (:class:`pandahrc.operator.HumanOperator`: arm impedance, grip transient, tremor). Its grip
  point on the body is drawn from the same generator, before the person's own draws.
- :class:`MovingHead` (Paper V Sec. 5): an operator's head, a sphere moving ``start -> near`` by
  minimum jerk, holding, then back; it answers each state with the head's centre at the next
  state's time, so a filter sees the pose of the state it answers.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np

from pandahrc.experiments.input_node import StateWithPose
from pandahrc.model.dynamics import RobotModel
from pandahrc.operator import HumanOperator, body_pose, grip_point, load_profiles, minimum_jerk
from pandahrc.plant.scene import build_scene
from pandahrc.stages.human_operator import AppliedWrench


class GuidingOperator:
    """One person's hand on ``body``: engage toward ``intent`` at ``engage_at``, release at ``release_at``."""

    def __init__(self, spec: Mapping[str, Any], seed: int, intent: np.ndarray) -> None:
        rng = np.random.default_rng(int(seed))
        profile = load_profiles()[str(spec.get("profile", "operator_1"))]
        self.body = str(spec.get("body", "panda_hand"))
        point = grip_point(build_scene(None).model, self.body, rng)
        self.operator = HumanOperator(profile, rng, body=self.body, point_in_body=point)
        self.engage_at = float(spec.get("engage_at", 1.2))
        self.release_at = float(spec.get("release_at", 4.0))
        self.intent = np.asarray(spec.get("intent", intent), dtype=float)
        self.model = RobotModel()
        self._engaged = self._released = False
        self.max_force = 0.0

    def step(self, inputs: StateWithPose) -> AppliedWrench:
        t = inputs.stamp_ns * 1e-9
        op = self.operator
        if not self._engaged and t >= self.engage_at:
            op.engage(t, self.intent)
            self._engaged = True
        if self._engaged and not self._released and t >= self.release_at:
            op.release(t)
            self._released = True
        force, torque = op.wrench(t, None, body_pose(self.model, inputs.q, inputs.dq, self.body))
        self.max_force = max(self.max_force, float(np.linalg.norm(force)))
        return AppliedWrench(inputs.stamp_ns, self.body, np.concatenate([force, torque]), float(op.last.grip))


class HeadState(NamedTuple):
    """The head's centre [m], velocity [m/s] and acceleration [m/s^2] at one time."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


def head_position(spec: Mapping[str, Any], t: float) -> HeadState:
    """Head centre, velocity and acceleration: ``start -> near`` by minimum jerk, hold, back to ``start``."""
    start = np.asarray(spec["start"], dtype=float)
    near = np.asarray(spec["near"], dtype=float)
    t_in, T_in = float(spec.get("approach_at", 0.5)), float(spec.get("approach_duration", 1.0))
    t_out, T_out = float(spec.get("retreat_at", 3.0)), float(spec.get("retreat_duration", 1.0))
    a, b, t0, T = (start, near, t_in, T_in) if t < t_out else (near, start, t_out, T_out)
    s = min(max((t - t0) / T, 0.0), 1.0)
    pos, vel = minimum_jerk(a, b, T, t - t0)
    acc = (b - a) * (60.0 * s - 180.0 * s * s + 120.0 * s**3) / (T * T) if 0.0 < s < 1.0 else np.zeros(3)
    return HeadState(pos, vel, acc)


class HeadPose(NamedTuple):
    """The obstacle pose an input publishes: ``position`` of ``name`` at ``stamp_ns``."""

    stamp_ns: int
    name: str
    position: np.ndarray


class MovingHead:
    """Answers state ``k`` with the head's centre at the next state's time (``dt`` later)."""

    def __init__(self, spec: Mapping[str, Any], name: str = "head", dt_ns: int = 1_000_000) -> None:
        self.spec = dict(spec)
        self.name = name
        self.radius = float(self.spec.get("radius", 0.1))
        self.dt_ns = dt_ns

    def at(self, stamp_ns: int) -> HeadPose:
        return HeadPose(stamp_ns, self.name, head_position(self.spec, stamp_ns * 1e-9).position)

    def step(self, inputs: StateWithPose) -> HeadPose:
        return self.at(inputs.stamp_ns + self.dt_ns)
