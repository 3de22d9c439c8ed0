"""Kinesthetic demonstrations: a simulated person leads the compliant robot through a task.

:func:`record_demonstration` produces the demonstration bags shipped in ``bags/demo_<task>/``:
the robot runs the Cartesian impedance law in a teaching setting (zero translational
stiffness, light damping, a soft orientation spring) while a :class:`pandahrc.operator.HumanOperator`
holds ``panda_hand`` and moves it by minimum-jerk hand motions through the task's way points
(``demonstration.waypoints`` of the task file, targets of the peg tip). The person works by
sight: after each move, once the peg has come to rest, the remaining tip error is added to the
next hand intent (a corrective sub-move) until it is within the way point's tolerance. All
imperfections (reaction delay, tremor, arm impedance, grasp transient) are drawn from the
task's operator profile, and per sub-move an aiming error perpendicular to the move
(``aim_error`` x its length) and an overshoot along it (``U(0, overshoot)``), all with the seeded
generator, so a seed reproduces the bag. (The profile's own ``direction_error`` and ``overshoot``
are set to 0 in the task files: on a re-targeted move :class:`HumanOperator` applies them to the
whole displacement since the grip onset, not to the corrective sub-move.) A move is over when
the person's hand target has reached the aimed point and the peg is at rest.

The EE pose is recorded as ``geometry_msgs/PoseStamped`` on ``/franka_robot_state_broadcaster/current_pose``
(every ``record_every`` ms) with :class:`pandahrc.learning.pose_bag.PoseBagWriter`;
:func:`load_demonstration` reads it back as a time-indexed :class:`PoseTrajectory` on the 1 ms grid.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from pandahrc.control.cartesian_impedance import CartesianImpedance, ImpedanceGains, ImpedanceInputs
from pandahrc.learning.pose_bag import BagError, PoseBagWriter, read_poses
from pandahrc.learning.pose_trajectory import PoseTrajectory
from pandahrc.learning.tasks import Task, load_task
from pandahrc.model.dynamics import RobotModel
from pandahrc.operator import HumanOperator, OperatorProfile, Span, body_pose, load_profiles
from pandahrc.plant.simulated_panda import SimulatedPanda
from pandahrc.ros.topics import CURRENT_POSE

DEMO_TOPIC = CURRENT_POSE
MIN_DURATION = 0.5  # s, shorter demonstrations are refused
MAX_GAP = 0.05  # s, a larger gap between consecutive poses means lost data
MIN_MOVE_TIME = 0.3  # s after the hand starts before the person looks for the end of a move
HAND_ARRIVED = 3e-4  # m, hand target this close to the aimed point: the move is over (tremor ~5e-5 m)


class DemonstrationError(ValueError):
    """A demonstration that cannot be recorded or used; one-line message."""


class DemonstrationSummary(NamedTuple):
    """What :func:`record_demonstration` did."""

    path: Path  # the bag folder
    duration: float  # s of recorded motion
    messages: int  # poses written
    corrections: int  # corrective sub-moves the person made
    completed: bool  # the task was completed under guidance
    detail: str  # the task evaluator's one-line verdict
    size_bytes: int  # size of the .mcap file


def demonstrator_profile(spec: dict[str, Any]) -> OperatorProfile:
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


def _aimed(move: np.ndarray, aim_error: float, overshoot: float, rng: np.random.Generator) -> np.ndarray:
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


def _gains(spec: dict[str, Any], key: str, default: list[float]) -> np.ndarray:
    return np.asarray(spec.get(key, default), dtype=float)


def record_demonstration(
    task: str | Task,
    path: str | Path,
    seed: int = 0,
    on_progress: Callable[[float], None] | None = None,
    log: Callable[[str], None] | None = None,
) -> DemonstrationSummary:
    """Record one kinesthetic demonstration of ``task`` into the bag folder ``path``.

    Raises :class:`DemonstrationError` if the simulated person does not complete the task
    within ``demonstration.max_duration`` (no bag is left behind then).
    """
    task = load_task(task) if isinstance(task, str) else task
    demo = task.demonstration
    if not demo.get("waypoints"):
        raise DemonstrationError(f"task {task.name!r} has no demonstration.waypoints")
    rng = np.random.default_rng(seed)
    plant = SimulatedPanda(task.plant_config(seed))
    model = RobotModel()
    fixture = task.fixture()
    hole = task.hole
    teach = demo.get("teach") or {}
    law = CartesianImpedance(
        ImpedanceGains(
            stiffness=_gains(teach, "stiffness", [0.0] * 3 + [10.0] * 3),
            damping=_gains(teach, "damping", [10.0] * 3 + [1.5] * 3),
            nullspace_stiffness=float(teach.get("nullspace_stiffness", 0.0 if task.dof == 6 else 5.0)),
        )
    )
    profile = demonstrator_profile(demo.get("operator") or {})
    grip = np.asarray(demo.get("grip_point", [0.0, 0.0, 0.05]), dtype=float)
    op = HumanOperator(profile, rng, body="panda_hand", point_in_body=grip)
    waypoints = [
        (np.asarray(w["tip"], dtype=float), w.get("tolerance"), int(w.get("max_corrections", 4)))
        for w in demo["waypoints"]
    ]
    start_delay = float(demo.get("start_delay", 0.3))
    settle_speed = float(demo.get("settle_speed", 0.003))
    settle_time = float(demo.get("settle_time", 0.2))
    hold_after = float(demo.get("hold_after", 1.0))
    max_duration = float(demo.get("max_duration", 30.0))
    record_every = max(1, int(demo.get("record_every", 1)))
    aim_error = float(demo.get("aim_error", 0.0))
    overshoot = float(demo.get("overshoot", 0.0))

    s = plant.state
    dyn = model.compute(s.q, s.dq)
    out = None
    q_hold = s.ee_quaternion.copy()
    law.reset(ImpedanceInputs(s.q, s.dq, dyn, s.ee_position, q_hold))
    writer = PoseBagWriter(path, [DEMO_TOPIC])
    messages = 0
    corrections = 0
    wp_index = 0
    corrections_here = 0
    phase = "wait"  # wait -> move (re-targeted per sub-move) -> done
    move_started = np.inf
    intent = np.zeros(3)
    longest_move = profile.move_duration.hi * (1.5 if profile.overshoot.hi > 0.0 else 1.0) + 0.5
    still_since: float | None = None
    end_time: float | None = None
    try:
        k = 0
        while True:
            t = s.time
            if k % record_every == 0:
                writer.write(DEMO_TOPIC, s.time_ns, s.ee_position, s.ee_quaternion)
                messages += 1
            if end_time is not None and t >= end_time:
                break
            if t > max_duration:
                raise DemonstrationError(
                    f"the simulated operator did not finish {task.name!r} within {max_duration:.0f} s "
                    f"(way point {wp_index + 1}/{len(waypoints)}, seed {seed})"
                )
            dyn = model.compute(s.q, s.dq)
            pose = body_pose(model, s.q, s.dq, "panda_hand")
            grip_now, _ = pose.point(grip)
            tip, _ = hole.tip(s)
            # -- the person's decisions (by sight, with the peg at rest) --
            speed = float(np.linalg.norm(dyn.J[:3] @ s.dq))
            still_since = (still_since if still_since is not None else t) if speed < settle_speed else None
            at_rest = still_since is not None and t - still_since >= settle_time
            # the person's own hand has arrived where it aimed (or the longest move is surely over)
            hand_done = bool(np.linalg.norm(op.last.hand_target - intent) < HAND_ARRIVED) or (
                t >= move_started + longest_move
            )
            target, tol, max_corr = waypoints[wp_index]
            if phase == "wait" and t >= start_delay:
                intent = grip_now + _aimed(target - tip, aim_error, overshoot, rng)
                move_started = op.engage(t, intent)
                phase = "move"
            elif phase == "move" and t >= move_started + MIN_MOVE_TIME and at_rest and hand_done:
                error = target - tip
                if log is not None:
                    err_mm = np.round(error * 1e3, 2).tolist()
                    log(f"t={t:.3f} way point {wp_index + 1}: tip error {err_mm} mm")
                if tol is not None and np.linalg.norm(error) > float(tol) and corrections_here < max_corr:
                    corrections += 1
                    corrections_here += 1
                elif wp_index + 1 < len(waypoints):
                    wp_index += 1
                    corrections_here = 0
                    error = waypoints[wp_index][0] - tip
                else:
                    end = op.release(t)
                    end_time = (end if end is not None else t) + hold_after
                    phase = "done"
                    error = None
                if error is not None:
                    intent = intent + _aimed(error, aim_error, overshoot, rng)
                    move_started = op.engage(t, intent)
            # -- the hand's wrench and the fixture's (detent) wrench on panda_hand --
            force, torque = op.wrench(t, s, pose)
            extra = fixture.after_step(s) if k > 0 else None
            if extra is not None:
                force = force + extra.force
                torque = torque + extra.torque
            plant.apply_wrench("panda_hand", force, torque)
            out = law.compute(ImpedanceInputs(s.q, s.dq, dyn, dyn.position, q_hold, twist_d=np.zeros(6)))
            plant.submit("torque", out.tau)
            s = plant.step()
            k += 1
            if on_progress is not None and k % 1000 == 0:
                on_progress(t)
        fixture.after_step(s)
        result = fixture.result()
        if not result.completed:
            raise DemonstrationError(
                f"the guided demonstration of {task.name!r} failed: {result.detail} (seed {seed})"
            )
    except BaseException:
        writer.abort()
        raise
    mcap = writer.close()
    return DemonstrationSummary(
        path=Path(path),
        duration=s.time,
        messages=messages,
        corrections=corrections,
        completed=result.completed,
        detail=result.detail,
        size_bytes=mcap.stat().st_size,
    )


def load_demonstration(bag: str | Path, topic: str = DEMO_TOPIC) -> PoseTrajectory:
    """The demonstration ``xi_R`` of a bag as a 1 ms time-indexed trajectory (timing kept).

    Raises :class:`BagError` for an unreadable/truncated bag or a missing pose topic and
    :class:`DemonstrationError` for unusable content (too short, gaps, unordered stamps).
    """
    series = read_poses(bag, topic)
    t = (series.stamps_ns - series.stamps_ns[0]) * 1e-9
    if t.size < 2 or t[-1] < MIN_DURATION:
        raise DemonstrationError(
            f"demonstration in {str(bag)!r} lasts {t[-1] if t.size else 0.0:.3f} s "
            f"(< {MIN_DURATION} s) on {topic}"
        )
    gaps = np.diff(t)
    if np.any(gaps <= 0):
        raise DemonstrationError(f"demonstration in {str(bag)!r} has repeated or unordered stamps on {topic}")
    if gaps.max() > MAX_GAP:
        k = int(np.argmax(gaps))
        raise DemonstrationError(
            f"demonstration in {str(bag)!r} has a {gaps.max() * 1e3:.0f} ms gap at t = {t[k]:.3f} s "
            f"on {topic} "
            "(lost messages)"
        )
    norms = np.linalg.norm(series.quaternions, axis=1)
    if np.any(np.abs(norms - 1.0) > 1e-3):
        raise DemonstrationError(f"demonstration in {str(bag)!r} has non-unit quaternions on {topic}")
    return PoseTrajectory.from_samples(series.stamps_ns * 1e-9, series.positions, series.quaternions)


__all__ = [
    "DEMO_TOPIC",
    "BagError",
    "DemonstrationError",
    "DemonstrationSummary",
    "load_demonstration",
    "record_demonstration",
]
