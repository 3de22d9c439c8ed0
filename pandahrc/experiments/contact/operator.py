"""The episode's scripted person: when to grab which link, which way to push, when to let go.

Per state (stamp ``t``, ``q``, ``dq``, the EE position and the ground-truth contact wrench, which
stands for what the person sees: the peg touching the box), as Paper II Sec. 3.2's protocol:

- ``coop_free``: the person decides ``engage_after`` s into the episode;
- ``coop_collision``: ``engage_after`` s after the robot first touched the environment;
- the push: :func:`displacement` of the grip point away from the robot's own path
  (:meth:`pandahrc.operator.HumanOperator.engage` with ``displacement``); the release decision
  ``hold`` s after the grip onset;
- the hand's wrench on the held link from its pose and velocity at ``(q, dq)``.

Without a person (``free``, ``collision``) the stage answers every state with a zero wrench.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from pandahrc.experiments.contact.peg_in_hole import PegInHoleTask, ReferenceTrajectory
from pandahrc.model.dynamics import RobotModel
from pandahrc.operator.body_pose import body_pose
from pandahrc.operator.human_operator import HumanOperator
from pandahrc.stages.base import Stage
from pandahrc.stages.human_operator import AppliedWrench

NO_BODY = "panda_hand"  # the body a zero wrench names when nobody holds the robot


class PersonInput(NamedTuple):
    """What the person reads of a state."""

    stamp_ns: int
    q: np.ndarray  # (7,) rad
    dq: np.ndarray  # (7,) rad/s
    ee_position: np.ndarray  # (3,) m, base frame
    contact_wrench: np.ndarray  # (6,) ground-truth robot-environment contact wrench (zero: no contact)


def displacement(
    purpose: str,
    tcp: np.ndarray,
    motion: np.ndarray,
    reference_end: np.ndarray,
    task: PegInHoleTask,
    rng: np.random.Generator,
) -> np.ndarray:
    """How far (world, m) the operator wants the grip point away from the robot's own path.

    ``help``: horizontally by the reference's miss of the hole (or toward the hole from the TCP
    when the reference is good), slightly up; ``deflect``: sideways of the motion, slightly up;
    ``lift``: up. Lengths 5-12 cm.
    """
    length = rng.uniform(0.05, 0.12)
    if purpose == "help":
        miss = task.hole - reference_end[:2]
        if np.linalg.norm(miss) < 0.01:
            miss = task.hole - tcp[:2]
        n = float(np.linalg.norm(miss))
        if n > 1e-3:
            d = np.array([*(miss / n * float(np.clip(n, 0.05, 0.12))), rng.uniform(0.0, 0.03)])
            return d
        purpose = "lift"
    if purpose == "lift":
        return np.array([*(rng.normal(0.0, 0.015, size=2)), length])
    side = np.array([-motion[1], motion[0], 0.0]) if np.linalg.norm(motion[:2]) > 1e-3 else rng.normal(size=3)
    side[2] = 0.0
    side /= max(float(np.linalg.norm(side)), 1e-9)
    side *= rng.choice([-1.0, 1.0]) * length
    side[2] = rng.uniform(0.0, 0.03)
    return side


@dataclass
class PersonPlan:
    """An episode's person, drawn before the run (the draws continue in ``rng`` during it)."""

    kind: str  # episode kind
    operator: HumanOperator | None
    purpose: str
    engage_after: float  # [s]
    hold: float  # [s]
    reference: ReferenceTrajectory
    task: PegInHoleTask
    rng: np.random.Generator


class PegOperatorStage(Stage[PersonInput, AppliedWrench]):
    """One step per state; keeps the grip level and the force norm of every step."""

    def __init__(self, plan: PersonPlan, model: RobotModel | None = None) -> None:
        self.plan = plan
        self.model = model or RobotModel()
        self.first_contact: float | None = None  # [s]
        self._decided = self._released = False
        self.stamps: list[int] = []
        self.grip: list[float] = []
        self.force: list[float] = []  # |F_op| [N]

    @property
    def body(self) -> str:
        op = self.plan.operator
        return NO_BODY if op is None else op.body

    def configure(self, values: Mapping[str, Any]) -> None:
        if values:
            raise ValueError(f"the episode's person takes no settings, got {sorted(values)}")

    def _decide(self, t: float, tcp: np.ndarray, op: HumanOperator) -> None:
        p = self.plan
        due = p.engage_after if p.kind == "coop_free" else None
        if p.kind != "coop_free" and self.first_contact is not None:
            due = self.first_contact + p.engage_after
        if due is None or t < due:
            return
        motion = p.reference.position(t + 0.3) - p.reference.position(t)
        if np.linalg.norm(motion) < 1e-3:
            motion = p.reference.waypoints[-1] - tcp
        push = displacement(p.purpose, tcp, motion, p.reference.waypoints[-1], p.task, p.rng)
        op.engage(t, displacement=push)
        self._decided = True

    def step(self, inputs: PersonInput) -> AppliedWrench:
        t = inputs.stamp_ns * 1e-9
        if self.first_contact is None and inputs.contact_wrench.any():
            self.first_contact = t
        self.stamps.append(inputs.stamp_ns)
        op = self.plan.operator
        if op is None:
            self.grip.append(0.0)
            self.force.append(0.0)
            return AppliedWrench(inputs.stamp_ns, NO_BODY, np.zeros(6), 0.0)
        if not self._decided:
            self._decide(t, inputs.ee_position, op)
        elif not self._released and op.grip_onset is not None and t >= op.grip_onset + self.plan.hold:
            op.release(t)
            self._released = True
        f, tq = op.wrench(t, None, body_pose(self.model, inputs.q, inputs.dq, op.body))
        self.grip.append(float(op.last.grip))
        self.force.append(float(np.linalg.norm(f)))
        return AppliedWrench(inputs.stamp_ns, op.body, np.concatenate([f, tq]), float(op.last.grip))
