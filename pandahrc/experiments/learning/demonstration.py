"""Kinesthetic demonstrations (Paper III Sec. 4.1): a simulated person leads the compliant
robot through a task, and the EE pose is the demonstration bag.

:func:`record_demonstration` produces the demonstration bags shipped in ``bags/demo_<task>/``:
``cartesian_impedance_controller`` in a teaching setting (``demonstration.teach`` of the task
file: zero translational stiffness, light damping, a soft orientation spring holding the
initial orientation) while the task's person
(:class:`~pandahrc.experiments.learning.persons.DemonstratorStage`) holds ``panda_hand`` and
leads the peg through the way points; through the nodes or on the direct closed loop
(:func:`~pandahrc.experiments.learning.loop.run_impedance`), the same seed giving the same bag.
The run ends ``hold_after`` s after the person lets go.

The EE pose is written as ``geometry_msgs/PoseStamped`` on
``/franka_robot_state_broadcaster/current_pose`` (every ``record_every`` ms) with
:class:`pandahrc.learning.pose_bag.PoseBagWriter`;
:func:`pandahrc.learning.demonstration_bag.load_demonstration` reads it back as a time-indexed
trajectory on the 1 ms grid.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from pandahrc.experiments.learning.loop import ImpedanceRun, run_impedance
from pandahrc.experiments.learning.persons import DemonstratorStage
from pandahrc.experiments.learning.tasks import Task, load_task
from pandahrc.learning.demonstration_bag import DEMO_TOPIC, DemonstrationError
from pandahrc.learning.pose_bag import PoseBagWriter
from pandahrc.plant.robot_state import RobotState


class DemonstrationSummary(NamedTuple):
    """What :func:`record_demonstration` did."""

    path: Path  # the bag folder
    duration: float  # s of recorded motion
    messages: int  # poses written
    corrections: int  # corrective sub-moves the person made
    completed: bool  # the task was completed under guidance
    detail: str  # the task evaluator's one-line verdict
    size_bytes: int  # size of the .mcap file
    digest: str  # sha256 of the joint-state stream (the hardware node's)
    via: str  # nodes | direct


def teach_values(task: Task) -> dict[str, Any]:
    """The controller's parameters while the person teaches (``demonstration.teach``)."""
    teach = task.demonstration.get("teach") or {}
    return {
        "stiffness": [float(v) for v in teach.get("stiffness", [0.0] * 3 + [10.0] * 3)],
        "damping": [float(v) for v in teach.get("damping", [10.0] * 3 + [1.5] * 3)],
        "nullspace_stiffness": float(teach.get("nullspace_stiffness", 0.0 if task.dof == 6 else 5.0)),
        "equilibrium_filter": 1.0,  # the initial pose, held
    }


def demonstrate(
    task: Task,
    seed: int = 0,
    via: str = "direct",
    on_progress: Callable[[float], None] | None = None,
    log: Callable[[str], None] | None = None,
) -> tuple[ImpedanceRun, DemonstratorStage, Any]:
    """One guided run of ``task``: the run (every state to the end), the person and the task's
    evaluation; raises :class:`DemonstrationError` if the person does not finish within
    ``demonstration.max_duration``."""
    person = DemonstratorStage(task, seed, log=log)
    fixture = task.fixture()
    max_duration = float(task.demonstration.get("max_duration", 30.0))

    def observe(state: RobotState) -> bool:
        fixture.after_step(state)
        if on_progress is not None and state.time_ns % 1_000_000_000 == 0:
            on_progress(state.time)
        return person.finished(state.time)

    run = run_impedance(
        task, seed, teach_values(task), max_duration + 1e-3, via, person=person, observe=observe
    )
    if not person.finished(run.final.time):
        raise DemonstrationError(
            f"the simulated operator did not finish {task.name!r} within {max_duration:.0f} s "
            f"(way point {person.wp_index + 1}/{len(person.waypoints)}, seed {seed})"
        )
    return run, person, fixture


def record_demonstration(
    task: str | Task,
    path: str | Path,
    seed: int = 0,
    on_progress: Callable[[float], None] | None = None,
    log: Callable[[str], None] | None = None,
    via: str = "direct",
) -> DemonstrationSummary:
    """Record one kinesthetic demonstration of ``task`` into the bag folder ``path``.

    Raises :class:`DemonstrationError` if the simulated person does not complete the task
    within ``demonstration.max_duration`` (no bag is left behind then).
    """
    task = load_task(task) if isinstance(task, str) else task
    record_every = max(1, int(task.demonstration.get("record_every", 1)))
    writer = PoseBagWriter(path, [DEMO_TOPIC])
    try:
        run, person, fixture = demonstrate(task, seed, via, on_progress, log)
        result = fixture.result()
        if not result.completed:
            raise DemonstrationError(
                f"the guided demonstration of {task.name!r} failed: {result.detail} (seed {seed})"
            )
        stamps = np.round(run.t * 1e9).astype(np.int64)
        messages = 0
        for k in range(0, len(stamps), record_every):
            writer.write(DEMO_TOPIC, int(stamps[k]), run.positions[k], run.quaternions[k])
            messages += 1
    except BaseException:
        writer.abort()
        raise
    mcap = writer.close()
    return DemonstrationSummary(
        path=Path(path),
        duration=run.final.time,
        messages=messages,
        corrections=person.corrections,
        completed=result.completed,
        detail=result.detail,
        size_bytes=mcap.stat().st_size,
        digest=run.digest,
        via=via,
    )


__all__ = ["DemonstrationSummary", "demonstrate", "record_demonstration", "teach_values"]
