"""An infeasible or failed QP never passes through: the documented fallback is used and counted."""

from __future__ import annotations

import numpy as np

from pandahrc.geometry import Sphere
from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import Q_READY
from pandahrc.safety.cartesian_filter import CartesianFilterInputs, CartesianSafetyFilter
from pandahrc.safety.fallback import StandstillFallback
from pandahrc.safety.nullspace_filter import NullspaceFilterInputs, NullspaceSafetyFilter
from pandahrc.safety.obstacle_tracking import MovingObstacle
from pandahrc.safety.parameters import CartesianFilterParameters, FallbackParameters
from pandahrc.safety.qp_solver import WarmStartedQP

MODEL = RobotModel()


def test_qp_reports_infeasible_rows():
    qp = WarmStartedQP(np.eye(2), 4)
    res = qp.solve(np.array([[1.0, 0.0], [-1.0, 0.0]]), np.array([-1.0, -1.0]))  # x <= -1 and x >= 1
    assert not res.ok and res.status != "solved"
    assert res.violation > 0.5
    fresh = WarmStartedQP(np.eye(2), 4)
    ok = fresh.solve(np.array([[1.0, 0.0]]), np.array([-1.0]))  # projection of 0 onto x <= -1
    assert ok.ok and abs(ok.x[0] + 1.0) < 1e-6 and abs(ok.x[1]) < 1e-9


def test_cartesian_infeasible_qp_uses_standstill_damping_and_counts():
    q = Q_READY.copy()
    q[6] = -np.pi / 2
    dq = np.zeros(7)
    dyn = MODEL.compute(q, dq, drift=True)
    p = dyn.position
    # at rest between two obstacles on opposite sides, both inside D_s (h < 0): the rows demand
    # dh_a/dt >= -kappa(h_a) > 0 and dh_b/dt > 0 with dh_a/dt = -dh_b/dt: infeasible
    obstacles = (
        MovingObstacle(Sphere("a", p + [0.03, 0.0, 0.0], 0.0)),
        MovingObstacle(Sphere("b", p - [0.03, 0.0, 0.0], 0.0)),
    )
    fb = FallbackParameters(joint_damping=np.full(7, 25.0))
    flt = CartesianSafetyFilter(CartesianFilterParameters(), fb)
    tau_nom = np.full(7, 1.0)
    out = flt.compute(CartesianFilterInputs(q, dq, dyn, tau_nom, np.zeros(7), obstacles))
    assert out.fallback and out.qp_status != "solved" and flt.fallback_count == 1
    np.testing.assert_allclose(out.tau[:6], dyn.coriolis[:6] - 25.0 * dq[:6], atol=1e-12)
    assert out.tau[6] == tau_nom[6]  # locked joint: passed through
    assert not np.allclose(out.tau, tau_nom)
    flt.compute(CartesianFilterInputs(q, dq, dyn, tau_nom, np.zeros(7), obstacles))
    assert flt.fallback_count == 2 and flt.fallback.counter.reasons[out.qp_status] == 2


def test_nullspace_failure_shuts_the_nullspace_motion_down():
    q = Q_READY.copy()
    dq = np.array([0.0, 0.1, 0.0, 0.1, 0.0, 0.0, 0.0])
    dyn = MODEL.compute(q, dq)
    flt = NullspaceSafetyFilter()
    # an obstacle overlapping the elbow link axis (|drho| = 0): the barrier is degenerate
    flt.capsules.update(q, dq)
    link4 = next(s for s in flt.capsules.segments() if s[0] == "panda_link4")
    centre = 0.5 * (link4[1] + link4[2])
    out = flt.compute(
        NullspaceFilterInputs(
            q, dq, dyn, np.zeros(7), np.zeros(7), q + 0.2, (MovingObstacle(Sphere("head", centre, 0.1)),)
        )
    )
    assert out.fallback and flt.fallback_count == 1
    assert abs(out.stiffness - flt.params.min_gain) < 1e-12
    assert abs(out.damping - FallbackParameters().nullspace_damping) < 1e-12
    # the fallback torque is a null-space torque: no EE acceleration in the model
    acc = dyn.J @ np.linalg.solve(dyn.M, out.tau)
    np.testing.assert_allclose(acc, 0.0, atol=1e-9)


def test_standstill_fallback_is_joint_damping_plus_coriolis():
    fb = StandstillFallback(FallbackParameters(joint_damping=np.arange(1.0, 8.0)))
    dq = np.linspace(-0.3, 0.3, 7)
    c = np.full(7, 0.5)
    np.testing.assert_allclose(fb.torque(dq, c, "x"), c - np.arange(1.0, 8.0) * dq)
    np.testing.assert_allclose(fb.torque(dq[:6], c[:6], "x"), c[:6] - np.arange(1.0, 7.0) * dq[:6])  # 6-DOF
    assert fb.counter.count == 2 and fb.counter.reasons["x"] == 2
    assert float(dq @ (fb.torque(dq, np.zeros(7), "x"))) < 0.0  # dissipative
