"""Trajectory MPC (Paper I Eqs. 10-14): terminal constraint, optimality, bounds with null-space motion."""

import numpy as np
import pytest

from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import PANDA_LIMITS
from pandahrc.stiction.bounds import JointBounds
from pandahrc.stiction.dual_mode import DualModeController, DualModeInputs, DualModeSettings
from pandahrc.stiction.foh import foh_model, foh_step
from pandahrc.stiction.initial_state import InitialState
from pandahrc.stiction.mpc import MpcSettings, SolveRequest, TrajectoryMPC
from pandahrc.stiction.nullspace import NullSpaceSettings
from pandahrc.stiction.solver_worker import InlineSolver

Q0 = np.array([0.0, -0.79, 0.0, -2.36, 0.0, 1.57, 0.79])


def _x0(q, dq=None, ddq=None):
    return np.stack([q, np.zeros(7) if dq is None else dq, np.zeros(7) if ddq is None else ddq])


@pytest.mark.parametrize("remaining", [5.0, 0.8, 0.06])
def test_terminal_constraint_met_with_shrinking_horizon(remaining):
    mpc = TrajectoryMPC()
    rng = np.random.default_rng(4)
    goal = Q0 + rng.uniform(-0.3, 0.3, 7) * min(1.0, remaining**2)
    x0 = _x0(Q0, rng.uniform(-0.05, 0.05, 7), rng.uniform(-0.1, 0.1, 7))
    t_k = 10.0
    sol = mpc.solve(SolveRequest(t_k, x0, goal, t_k + remaining, JointBounds.from_limits()))
    assert sol.status == "solved"
    plan = sol.plan
    assert plan.h == pytest.approx(remaining / 25)  # Eq. 14
    np.testing.assert_allclose(plan.x[0], x0)  # starts where asked
    np.testing.assert_allclose(plan.x[-1, 0], goal, atol=1e-9)  # Eq. 11: q
    np.testing.assert_allclose(plan.x[-1, 1:], 0.0, atol=1e-8)  # at rest
    end = plan.sample(plan.t_final - 1e-7)
    np.testing.assert_allclose(end.q, goal, atol=1e-9)
    assert sol.terminal_residual < 1e-8


def test_solution_is_the_unconstrained_optimum_of_eq10():
    """Independent check: stack Eq. 5 by simulating unit inputs, solve the equality-constrained QP by KKT."""
    H, h = 25, 0.12
    m = foh_model(h)
    x0 = np.array([0.1, 0.2, -0.3])
    goal = 0.6

    def simulate(U):
        u = np.append(U, 0.0)  # u_H = 0
        xs, x = [], x0.copy()
        for j in range(H):
            x = foh_step(m, x, u[j], u[j + 1])
            xs.append(x)
        return np.array(xs)

    base = simulate(np.zeros(H))
    G = np.stack([simulate(np.eye(H)[i]) - base for i in range(H)], axis=-1)  # (H, 3, H)
    Qd = np.array([0.0, 1.0, 1.0])
    Hm = np.einsum("jki,k,jkl->il", G, Qd, G) + 1e-3 * np.eye(H)
    g = np.einsum("jki,k,jk->i", G, Qd, base)
    A = G[-1]
    b = np.array([goal, 0.0, 0.0]) - base[-1]
    kkt = np.block([[Hm, A.T], [A, np.zeros((3, 3))]])
    U_ref = np.linalg.solve(kkt, np.concatenate([-g, b]))[:H]

    mpc = TrajectoryMPC()
    q = Q0.copy()
    q[0] = x0[0]
    goals = Q0.copy()
    goals[0] = goal
    sol = mpc.solve(
        SolveRequest(
            0.0,
            np.stack([q, np.full(7, x0[1]), np.full(7, x0[2])]),
            goals,
            H * h,
            JointBounds.from_limits(velocity_scale=1.0),
        )
    )
    np.testing.assert_allclose(sol.plan.u[:H, 0], U_ref, rtol=1e-5, atol=1e-6 * np.max(np.abs(U_ref)))
    # the seven QPs were created once and are reused (warm start)
    qps = list(mpc._qps)
    mpc.solve(sol.request._replace(t_k=0.1, x0=np.stack(sol.plan.sample(0.1)[:3])))
    assert all(a is b for a, b in zip(qps, mpc._qps, strict=True))


def test_bounds_hold_with_nullspace_motion_added():
    """A fast move saturating the shrunk MPC velocity bound; dq_MPC + dq_NS stays within the Panda limits."""
    alpha, duration = 0.6, 1.6
    goal = Q0 + np.array([1.6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    # OL: every re-plan continues the previous plan, so each must stay feasible inside the shrunk bounds
    settings = DualModeSettings(
        nullspace=NullSpaceSettings(alpha=alpha),
        velocity_interpolation="foh",
        strategy=InitialState.OPEN_LOOP,
    )
    ctrl = DualModeController(settings)
    solver = InlineSolver(settings.mpc)
    model = RobotModel()
    q = Q0.copy()
    ctrl.set_goal(0.0, q, goal, duration)
    shrunk = ctrl.mpc_bounds()
    np.testing.assert_allclose(shrunk.dq_max, JointBounds.from_limits().dq_max - alpha)
    cmds, mpc_v = [], []
    for k in range(int((duration + 0.2) * 1000)):
        t = k * 1e-3
        z = np.zeros(7)
        out = ctrl.compute(DualModeInputs(t, q, z, model.jacobian(q), z, z, False))
        if out.request is not None:
            solver.submit(out.request)
        for sol in solver.poll():
            assert sol.status == "solved"
            # Eq. 13 at the nodes, with the null-space share removed (widened only to contain x0, which the
            # previous plan may have reached between its nodes)
            x0 = sol.request.x0
            assert np.all(np.abs(sol.plan.x[1:, 1]) <= np.maximum(shrunk.dq_max, np.abs(x0[1])) + 1e-6)
            assert np.all(np.abs(sol.plan.x[1:, 2]) <= np.maximum(shrunk.ddq_max, np.abs(x0[2])) + 1e-6)
            ctrl.offer(sol)
        cmds.append(out.command)
        mpc_v.append(out.dq_mpc)
        q = q + out.command * 1e-3  # kinematic robot
    cmds, mpc_v = np.array(cmds), np.array(mpc_v)
    assert np.max(np.abs(mpc_v[:, 0])) > 0.97 * shrunk.dq_max[0]  # the bound is active
    assert np.max(np.abs(cmds - mpc_v)) > 0.9 * alpha * 0.5  # null-space motion really added
    assert np.all(np.abs(cmds) <= PANDA_LIMITS.dq_max)
    acc = np.abs(np.diff(cmds, axis=0)) / 1e-3
    assert np.all(acc <= PANDA_LIMITS.ddq_max)
    np.testing.assert_allclose(cmds[-1], 0.0, atol=1e-9)  # at rest after T_F
    assert ctrl.stats.velocity_clipped == 0 and ctrl.stats.failed_solves == 0
    assert ctrl.stats.plans_installed == 16


def test_unreachable_requests_are_refused():
    mpc = TrajectoryMPC(MpcSettings())
    far = Q0.copy()
    far[0] = 5.0
    with pytest.raises(ValueError, match="outside"):
        mpc.solve(SolveRequest(0.0, _x0(Q0), far, 1.0, JointBounds.from_limits()))
    with pytest.raises(ValueError, match="after"):
        mpc.solve(SolveRequest(1.0, _x0(Q0), Q0, 1.0, JointBounds.from_limits()))
    with pytest.raises(ValueError, match="leaves no"):
        JointBounds.from_limits().shrunk_for_nullspace(2.5, 1.0)
