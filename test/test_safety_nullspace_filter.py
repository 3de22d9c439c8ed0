"""Paper V filter: the correction leaves the EE alone (model and plant), keeps h >= 0; q_D of Eq. 16."""

from __future__ import annotations

import numpy as np
import pytest

from pandahrc.experiments.safety.head import bench_tap, head_trial
from pandahrc.experiments.safety.settings import barrier_parameters, tank_parameters
from pandahrc.geometry import Sphere
from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import PANDA_LIMITS, Q_READY
from pandahrc.safety.capsules import RobotCapsules
from pandahrc.safety.nullspace_coordinates import nullspace_terms, nullspace_vector
from pandahrc.safety.nullspace_filter import NullspaceFilterInputs, NullspaceSafetyFilter
from pandahrc.safety.obstacle_tracking import MovingObstacle
from pandahrc.safety.parameters import NullspaceFilterParameters
from pandahrc.safety.posture import MidRangePosture
from pandahrc.safety.qp_solver import WarmStartedQP
from pandahrc.safety.reference import ReferenceNullspaceFilter
from pandahrc.scenarios.context import ScenarioContext
from pandahrc.scenarios.loader import load_scenario

MODEL = RobotModel()


def test_nullspace_coordinates_are_dynamically_consistent():
    q = Q_READY + np.array([0.2, -0.1, 0.3, 0.2, -0.2, 0.1, 0.3])
    dq = np.linspace(-0.2, 0.2, 7)
    dyn = MODEL.compute(q, dq)
    t = nullspace_terms(dyn.J, dyn.M, dq)
    np.testing.assert_allclose(dyn.J @ t.Z, 0.0, atol=1e-12)
    assert np.linalg.norm(t.Z) == pytest.approx(1.0)
    np.testing.assert_allclose(dyn.J @ np.linalg.solve(dyn.M, t.N), 0.0, atol=1e-10)  # J M^-1 N^T = 0
    assert float(t.N @ t.Z) == pytest.approx(1.0)
    assert float(nullspace_vector(dyn.J, -t.Z) @ t.Z) == pytest.approx(-1.0)  # sign kept continuous


def test_desired_posture_satisfies_eq_16_first_order_conditions():
    post = MidRangePosture(MODEL)
    q0 = np.array([0.4, -0.5, -0.5, -2.2, 0.3, 1.8, 0.5])
    p, R = MODEL.ee_pose(q0)
    res = post.solve(p, R, q0)
    assert res.pose_error < 1e-9 and res.stationarity < 1e-9
    assert np.linalg.norm(res.q - PANDA_LIMITS.q_mid) < np.linalg.norm(q0 - PANDA_LIMITS.q_mid)
    # a local minimum: small null-space moves keeping the pose do not get closer to q_mid
    z = nullspace_vector(MODEL.jacobian(res.q))
    for eps in (1e-3, -1e-3):
        q = post.track(p, R, res.q + eps * z, 0).q
        assert np.linalg.norm(q - PANDA_LIMITS.q_mid) >= np.linalg.norm(res.q - PANDA_LIMITS.q_mid) - 1e-9


def test_active_correction_produces_no_ee_acceleration():
    q = Q_READY.copy()
    z = nullspace_vector(MODEL.jacobian(q))
    dq = 0.8 * z  # pure self-motion toward a head that sits in the elbow's way
    dyn = MODEL.compute(q, dq)
    flt = NullspaceSafetyFilter(details=True)
    flt.capsules.update(q, dq)
    link4 = next(s for s in flt.capsules.segments() if s[0] == "panda_link4")
    centre = 0.5 * (link4[1] + link4[2])
    J4, _ = flt.capsules.point_kinematics("panda_link4", centre, dq)
    direction = J4 @ dq / np.linalg.norm(J4 @ dq)
    head = MovingObstacle(Sphere("head", centre + 0.32 * direction, 0.1))
    tau_nom = dyn.coriolis.copy()
    out = flt.compute(NullspaceFilterInputs(q, dq, dyn, tau_nom, np.zeros(7), q.copy(), (head,)))
    assert out.active and out.qp_status == "solved", out.qp_status
    assert out.damping > flt.d_n  # the filter brakes the self-motion (dd_n > 0)
    assert not np.allclose(out.tau, tau_nom)
    acc = dyn.J @ np.linalg.solve(dyn.M, out.tau - tau_nom)
    np.testing.assert_allclose(acc, 0.0, atol=1e-9)
    assert out.stiffness > 0 and out.damping > 0  # Eq. 44
    assert out.tank.energy >= flt.params.tank.floor
    # the corrected input satisfies every row it was given
    assert out.rows
    for row in out.rows:
        assert row.A @ out.variation <= row.b + 1e-6
    # without details: the same step, its points and rows left out
    plain = NullspaceSafetyFilter()
    lean = plain.compute(NullspaceFilterInputs(q, dq, dyn, tau_nom, np.zeros(7), q.copy(), (head,)))
    assert lean.points == () and lean.rows == ()
    assert lean.h_links == out.h_links == tuple((p.link, p.obstacle) for p in out.points)
    np.testing.assert_array_equal(lean.tau, out.tau)
    np.testing.assert_array_equal(lean.h, out.h)
    assert (lean.variation.tolist(), lean.h_min) == (out.variation.tolist(), out.h_min)


@pytest.fixture(scope="module")
def head_runs() -> dict:
    spec = load_scenario("cbf_head_nullspace")
    spec["duration"] = 2.2  # covers the approach, the activation and the held elbow
    ctx = ScenarioContext("cbf_head_nullspace", spec, seed=0, progress=False)
    trace: list[NullspaceFilterInputs] = []
    on = head_trial(ctx, True, via="direct", tap=bench_tap(trace=trace))
    off = head_trial(ctx, False, via="direct")
    return {"on": on, "off": off, "trace": trace, "spec": spec}


def test_head_scenario_keeps_h_nonnegative_and_the_ee_where_it_was(head_runs):
    on, off = head_runs["on"], head_runs["off"]
    assert on["min_h"] >= 0.0, on["min_h"]
    assert on["constraint_active_time"] > 0.3 and on["fallback_count"] == 0
    assert on["min_tank_energy"] >= 0.1
    assert off["min_h"] < 0.0  # without the filter the elbow enters the head's protective distance
    dev = np.linalg.norm(on["_trace"]["ee"] - off["_trace"]["ee"], axis=1).max()
    assert dev < 1e-3, dev


def test_filter_matches_the_reference_on_the_head_trace(head_runs):
    """Same inputs as the closed loop above into the optimised filter and the first implementation
    (pandahrc.safety.reference): same rows, points and activity; z within the QP tolerance; where
    z = 0 is feasible, the QP of the barrier and positivity rows (not run by the filter) indeed
    returns z = 0 (the tank row, also satisfied by z = 0 there, cannot change that)."""
    p = head_runs["spec"]["params"]
    params = NullspaceFilterParameters(
        barrier=barrier_parameters(p),
        tank=tank_parameters(p),
        nullspace_stiffness=float(p["nullspace_stiffness"]),
        nullspace_damping=float(p["nullspace_damping"]),
        beta=float(p["beta"]),
        activation_distance=float(p["activation_distance"]),
    )
    new = NullspaceSafetyFilter(params, RobotCapsules(MODEL), details=True)
    ref = ReferenceNullspaceFilter(params, RobotCapsules(MODEL))
    probe = WarmStartedQP(new.H, params.max_rows + 2, update_preconditioner=True)
    active = skipped = 0
    for x in head_runs["trace"]:
        a, b = new.compute(x), ref.compute(x)
        assert (a.active, a.qp_status, a.fallback) == (b.active, b.qp_status, b.fallback)
        assert a.h_links == b.h_links
        np.testing.assert_allclose(a.h, b.h, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(a.variation, b.variation, atol=1e-6)
        np.testing.assert_allclose(a.tau, b.tau, atol=1e-6)
        # z differs at the QP tolerance (~2e-8 here); the tank accumulates the bookings
        assert a.tank.energy == pytest.approx(b.tank.energy, abs=1e-7)
        for pa, pb in zip(a.points, b.points, strict=True):
            for field in ("point", "obstacle_point", "jacobian", "drift", "velocity"):
                np.testing.assert_allclose(getattr(pa, field), getattr(pb, field), atol=1e-12)
        for ra, rb in zip(a.rows, b.rows, strict=True):
            np.testing.assert_allclose(ra.A, rb.A, rtol=1e-9, atol=1e-12)
            assert ra.b == pytest.approx(rb.b, rel=1e-9, abs=1e-12)
        if a.active:
            active += 1
        elif a.rows and not a.fallback and a.stiffness >= params.min_gain:
            # rows present, all satisfied by z = 0 (positivity too: k_n >= min_gain): optimum 0
            C = np.array([r.A for r in a.rows] + [[-1.0, 0.0], [0.0, -1.0]])
            u = np.array([r.b for r in a.rows] + [a.stiffness - params.min_gain, a.damping - params.min_gain])
            res = probe.solve(C, u)
            assert res.ok and np.max(np.abs(res.x)) < 1e-7, res
            skipped += 1
    assert active > 300 and skipped > 300
