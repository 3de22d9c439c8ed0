"""Dual-mode controller (Paper I Algorithm 1) on the simulated plant: switching both ways, bumplessly."""

import numpy as np
import pytest

from pandahrc.contact.state_machine import ContactState
from pandahrc.experiments.stiction.motion import run_motion
from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import PANDA_LIMITS
from pandahrc.ros import topics
from pandahrc.stages.human_operator import AppliedWrench
from pandahrc.stiction.dual_mode import DualModeController, DualModeInputs, DualModeSettings, Mode

Q0 = np.array([0.0, -0.79, 0.0, -2.36, 0.0, 1.57, 0.79])
GOAL = np.array([0.0, -0.35, 0.0, -1.85, 0.0, 1.50, 0.79])


class _Guide:
    """A person who takes the robot at 1.0 s (labelled cooperation until 1.5 s, as a classifier
    would send it) and pushes the hand sideways with 2 N for 0.3 s; an input stage of the loop."""

    body = "panda_hand"

    def step(self, inputs):
        t = inputs.stamp_ns * 1e-9
        f = np.array([0.0, 2.0, 0.0]) if 1.0 - 1e-9 <= t < 1.3 - 1e-9 else np.zeros(3)
        t_next = t + 1e-3
        label = ContactState.COOP if 1.0 - 1e-9 <= t_next < 1.5 - 1e-9 else ContactState.FREE
        return AppliedWrench(inputs.stamp_ns, self.body, np.concatenate([f, np.zeros(3)]), 1.0, int(label))


def test_switch_to_lead_through_and_back_is_bumpless_and_still_reaches_the_goal():
    T_F = 3.0
    values = {"goal": GOAL.tolist(), "duration": T_F, "alpha": 0.3, "mode_source": "auto"}
    run = run_motion(
        Q0,
        3,
        values,
        T_F + 0.3,
        "direct",
        {"floor": False},
        person=_Guide(),
        series_topics=(topics.DESIRED_JOINT_STATES,),
    )
    torque = run.torque_mode
    assert not torque[:1000].any() and torque[1000:1500].all() and not torque[1500:].any()
    i_in, i_out = 1000, 1500
    assert run.t[i_in] == pytest.approx(1.0)
    displaced = run.ee_position[1300] - run.ee_position[1000]
    assert displaced[1] > 0.005  # the push moved the robot
    _, desired = run.series[topics.DESIRED_JOINT_STATES].arrays()
    tau_J_d = desired[:, 7:14]
    # into torque mode: the command starts at the torque being applied, then moves <= 1 Nm per cycle
    assert np.max(np.abs(run.command[i_in] - tau_J_d[i_in])) <= 1.0 + 1e-12
    steps = np.abs(np.diff(run.command[i_in:i_out], axis=0))
    assert np.max(steps) <= 1.0 + 1e-12
    # back to the velocity interface: the first command is the measured joint velocity
    np.testing.assert_allclose(run.command[i_out], run.dq[i_out], atol=1e-12)
    ddq = np.abs(np.diff(run.dq[i_in - 5 : i_out + 50], axis=0)) / 1e-3
    assert np.all(ddq <= PANDA_LIMITS.ddq_max)
    # the re-plan still reaches the goal at T_F
    stats = run.stats
    assert stats.deadline_postponed == 0
    # (a re-solve in the last metaperiods may be infeasible from the measured state; the previous plan,
    # which also ends at the goal at T_F, then continues: that is the designed fallback)
    assert stats.failed_solves <= 2 and stats.stale_discarded == 0 and stats.plans_installed >= 20
    goal_p, _ = RobotModel().ee_pose(GOAL)
    assert np.linalg.norm(run.final.ee_position - goal_p) < 1e-3  # the EE goal, within 1 mm
    np.testing.assert_allclose(run.final.q, GOAL, atol=1e-2)  # (residual along the null space)
    assert not run.final.current_errors


def _inputs(t, q, guidance=False):
    model = RobotModel()
    return DualModeInputs(t, q, np.zeros(7), model.jacobian(q), np.zeros(7), np.zeros(7), guidance)


def test_stale_and_late_plans():
    from pandahrc.stiction.solver_worker import InlineSolver

    ctrl = DualModeController(DualModeSettings())
    solver = InlineSolver()
    first = ctrl.set_goal(0.0, Q0, GOAL, 2.0)
    out = ctrl.compute(_inputs(0.0, Q0))
    assert out.request is first and out.interface == "velocity"
    solver.submit(first)
    (solution,) = solver.poll()
    # the plan arrives late (solve longer than the planned delay): installed on arrival
    for k in range(1, 30):
        ctrl.compute(_inputs(k * 1e-3, Q0))
    ctrl.offer(solution)
    out = ctrl.compute(_inputs(0.030, Q0))
    assert out.plan_installed and ctrl.stats.late_plans == 1
    # a request made before a mode switch is stale afterwards
    t = 0.12 - ctrl.settings.computation_delay  # the plan after the first (t_k = 0.02) starts at 0.12
    out = ctrl.compute(_inputs(t, Q0))
    assert out.request is not None
    ctrl.compute(_inputs(t + 1e-3, Q0, guidance=True))
    solver.submit(out.request)
    ctrl.offer(solver.poll()[0])
    assert ctrl.stats.stale_discarded == 1


def test_late_return_postpones_the_deadline():
    ctrl = DualModeController(DualModeSettings(min_return_time=1.0))
    ctrl.set_goal(0.0, Q0, GOAL, 2.0)
    ctrl.compute(_inputs(1.5, Q0, guidance=True))
    out = ctrl.compute(_inputs(1.8, Q0, guidance=False))
    assert out.mode == Mode.TRAJECTORY and out.request is not None
    assert out.request.t_final == pytest.approx(1.82 + 1.0)
    assert ctrl.stats.deadline_postponed == 1
