"""One learning iteration: the impedance-controlled robot executes a time-indexed reference.

Offline lockstep on :class:`SimulatedPanda` with the same cores the nodes use: each 1 ms cycle
the :class:`CartesianImpedance` law gets the reference sample ``xi_d[k]`` as its equilibrium
pose; its desired twist is zero, as in Paper III Eq. 8 (``F = K dxi - D dxi_dot``; the
identified ``delta = 0.64`` of Eq. 36 is the damping ratio of exactly that law on a ~10 kg
Cartesian mass). Sample ``k`` of the record is the state at ``t = k h`` before command ``k``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from pandahrc.control.cartesian_impedance import CartesianImpedance, ImpedanceInputs
from pandahrc.learning.cartesian_dynamics import CartesianDynamics, CartesianTerms
from pandahrc.learning.pose_trajectory import PoseTrajectory, time_derivative
from pandahrc.learning.tasks import Task, TaskResult
from pandahrc.model.dynamics import RobotModel
from pandahrc.plant.robot_state import RobotMode
from pandahrc.plant.simulated_panda import SimulatedPanda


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


def execute_reference(
    task: Task,
    reference: PoseTrajectory,
    seed: int,
    stride: int = 10,
    model: RobotModel | None = None,
    on_progress: Callable[[int, int], None] | None = None,
) -> ExecutionRecord:
    """Run ``reference`` once on a fresh plant of ``task`` (seeded) and record the execution."""
    t_wall = time.perf_counter()
    plant = SimulatedPanda(task.plant_config(seed))
    model = model or RobotModel()
    cartesian = CartesianDynamics(model, held=task.held_joints)
    law = CartesianImpedance(task.impedance_gains())
    fixture = task.fixture()
    n = len(reference)
    chart = reference.chart
    xi = np.empty((n, 6))
    force = np.empty((n, 6))
    positions = np.empty((n, 3))
    quats = np.empty((n, 4))
    terms: list[CartesianTerms] = []
    s = plant.state
    dyn = model.compute(s.q, s.dq)
    p_d, q_d = reference.pose(0)
    law.reset(ImpedanceInputs(s.q, s.dq, dyn, p_d, q_d))
    start_error = float(np.linalg.norm(s.ee_position - p_d))
    zero_twist = np.zeros(6)
    for k in range(n):
        positions[k] = s.ee_position
        quats[k] = s.ee_quaternion
        xi[k] = chart.to_vector(s.ee_position, s.ee_quaternion)
        if k % stride == 0:
            terms.append(cartesian.compute(s.q, s.dq))
        dyn = model.compute(s.q, s.dq)
        p_d, q_d = reference.pose(k)
        out = law.compute(ImpedanceInputs(s.q, s.dq, dyn, p_d, q_d, twist_d=zero_twist))
        force[k] = out.force
        if s.robot_mode != RobotMode.REFLEX:
            plant.submit("torque", out.tau)
        s = plant.step()
        wrench = fixture.after_step(s)
        if wrench is None:
            plant.apply_wrench("panda_hand", np.zeros(3), np.zeros(3))
        else:
            plant.apply_wrench("panda_hand", wrench.force, wrench.torque)
        if on_progress is not None and k % 500 == 0:
            on_progress(k, n)
    return ExecutionRecord(
        xi=xi,
        dxi=time_derivative(xi),
        force=force,
        positions=positions,
        quaternions=quats,
        terms=terms,
        stride=stride,
        result=fixture.result(),
        wall_time=time.perf_counter() - t_wall,
        start_error=start_error,
    )
