"""One learning iteration: the impedance-controlled robot executes a time-indexed reference.

``cartesian_impedance_controller`` follows the reference ``xi_d`` on its reference path (sample
``k`` is the equilibrium pose of cycle ``k``), its desired twist zero, as in Paper III Eq. 8
(``F = K dxi - D dxi_dot``; the identified ``delta = 0.64`` of Eq. 36 is the damping ratio of
exactly that law on a ~10 kg Cartesian mass), on the task's plant with the task's disturbance
(the snap-fit detent) as a scripted input; :func:`~pandahrc.experiments.learning.loop.run_impedance`
runs it through the nodes or on the direct closed loop with the same result. Sample ``k`` of
the record is the state at ``t = k h`` before command ``k``; the task's completion comes from
the simulator's ground truth after every step.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from pandahrc.experiments.learning.loop import run_impedance
from pandahrc.experiments.learning.persons import DetentStage
from pandahrc.experiments.learning.tasks import Task, TaskResult
from pandahrc.learning.cartesian_dynamics import CartesianDynamics, CartesianTerms
from pandahrc.learning.pose_trajectory import PoseTrajectory, time_derivative
from pandahrc.model.dynamics import RobotModel
from pandahrc.plant.robot_state import RobotState


class ExecutionRecord(NamedTuple):
    """What one execution produced, on the reference's 1 ms grid (N samples)."""

    xi: np.ndarray  # (N, 6) executed pose in the reference's chart [m; rad]
    dxi: np.ndarray  # (N, 6) d xi / dt, central differences [m/s; rad/s]
    force: np.ndarray  # (N, 6) impedance force F = -K e - D J dq (Eq. 8 without G_xi) [N; Nm]
    positions: np.ndarray  # (N, 3) EE position [m]
    quaternions: np.ndarray  # (N, 4) EE orientation [x, y, z, w]
    terms: list[CartesianTerms]  # M_xi, C_xi at every ``stride``-th sample (Eqs. 3-4)
    stride: int  # samples between entries of ``terms``
    result: TaskResult  # completion from the simulator
    wall_time: float  # s of wall clock for the execution
    start_error: float  # |p(0) - p_d(0)| [m]
    digest: str  # sha256 of the joint-state stream (the hardware node's)
    via: str  # nodes | direct


def impedance_values(task: Task) -> dict[str, Any]:
    """The controller's parameters for the task's impedance (Paper III Sec. 4: K, D, the
    null-space spring of the 7-DOF variant); the reference path overrides the equilibrium."""
    gains = task.impedance_gains()
    return {
        "stiffness": [float(v) for v in gains.stiffness],
        "damping": [float(v) for v in gains.damping_vector()],
        "nullspace_stiffness": float(gains.nullspace_stiffness),
        "delta_tau_max": float(gains.delta_tau_max),
        "equilibrium_filter": 1.0,
    }


def execute_reference(
    task: Task,
    reference: PoseTrajectory,
    seed: int,
    stride: int = 10,
    model: RobotModel | None = None,
    on_progress: Callable[[int, int], None] | None = None,
    via: str = "direct",
) -> ExecutionRecord:
    """Run ``reference`` once on a fresh plant of ``task`` (seeded) and record the execution."""
    t_wall = time.perf_counter()
    model = model or RobotModel()
    cartesian = CartesianDynamics(model, held=task.held_joints)
    fixture = task.fixture()
    n = len(reference)

    def observe(state: RobotState) -> bool:
        fixture.after_step(state)
        k = state.time_ns // 1_000_000
        if on_progress is not None and k % 500 == 1:
            on_progress(k - 1, n)
        return False

    person = DetentStage(task) if task.kind == "snap_fit" else None
    run = run_impedance(
        task, seed, impedance_values(task), n * 1e-3, via, reference=reference, person=person, observe=observe
    )
    if len(run.t) != n + 1 or len(run.force) < n:
        raise RuntimeError(
            f"execution recorded {len(run.t)} states and {len(run.force)} commands, not {n + 1}"
        )
    chart = reference.chart
    positions, quats = run.positions[:n], run.quaternions[:n]
    xi = np.array([chart.to_vector(p, q) for p, q in zip(positions, quats, strict=True)])
    terms = [cartesian.compute(run.q[k], run.dq[k]) for k in range(0, n, stride)]
    return ExecutionRecord(
        xi=xi,
        dxi=time_derivative(xi),
        force=run.force[:n],
        positions=positions,
        quaternions=quats,
        terms=terms,
        stride=stride,
        result=fixture.result(),
        wall_time=time.perf_counter() - t_wall,
        start_error=float(np.linalg.norm(positions[0] - reference.pose(0)[0])),
        digest=run.digest,
        via=via,
    )
