"""The optimised filter pieces against the first implementation (pandahrc.safety.reference) and an
exact QP solver: capsule kinematics, null-space vector, barrier rows, the QP wrapper, the reduced
null-space QP, and the Cartesian filter in a closed loop (same outputs within the QP tolerance;
skipping the QP when du = 0 is feasible gives exactly the QP's answer)."""

from __future__ import annotations

import daqp
import numpy as np
import pytest
from reduced_qp import reduced_problem

from pandahrc.control.cartesian_impedance import CartesianImpedance, ImpedanceGains, ImpedanceInputs
from pandahrc.control.orientation import quat_from_matrix
from pandahrc.geometry import Capsule, Sphere
from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import Q_READY
from pandahrc.plant.simulated_panda import PlantConfig, SimulatedPanda
from pandahrc.safety.barrier import braking_barrier
from pandahrc.safety.capsules import RobotCapsules
from pandahrc.safety.cartesian_filter import CartesianFilterInputs, CartesianSafetyFilter
from pandahrc.safety.nullspace_coordinates import (
    nullspace_terms,
    nullspace_terms_fast,
    nullspace_vector,
    nullspace_vector_qr,
)
from pandahrc.safety.nullspace_filter import NullspaceSafetyFilter
from pandahrc.safety.obstacle_tracking import MovingObstacle
from pandahrc.safety.parameters import BarrierParameters, CartesianFilterParameters
from pandahrc.safety.qp_solver import WarmStartedQP
from pandahrc.safety.reference import (
    ReferenceCapsules,
    ReferenceCartesianFilter,
    reference_barrier,
)

MODEL = RobotModel()


def test_capsule_kinematics_match_pinocchio_frame_queries():
    """One joint-Jacobian call + shifts to the points == four frame queries per point (old code)."""
    new, ref = RobotCapsules(MODEL), ReferenceCapsules(MODEL)
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(60):
        q = Q_READY + rng.normal(0.0, 0.5, 7)
        dq = rng.normal(0.0, 0.8, 7)
        new.update(q, dq)
        ref.update(q, dq)
        for a, b in zip(new.segments(), ref.segments(), strict=True):
            np.testing.assert_allclose(a[1], b[1], atol=1e-14)
            np.testing.assert_allclose(a[2], b[2], atol=1e-14)
        obstacles = (
            MovingObstacle(Sphere("s", rng.normal([0.3, 0.0, 0.5], 0.3), 0.1)),
            MovingObstacle(
                Capsule("c", rng.normal([0.3, 0.2, 0.3], 0.3), rng.normal([0.3, 0.2, 0.8], 0.3), 0.05)
            ),
        )
        for obs in obstacles:
            got, want = new.closest_points(obs, dq, 0.4), ref.closest_points(obs, dq, 0.4)
            assert [p.link for p in got] == [p.link for p in want]
            for x, y in zip(got, want, strict=True):
                for field in ("point", "obstacle_point", "jacobian", "drift", "velocity"):
                    np.testing.assert_allclose(
                        getattr(x, field), getattr(y, field), atol=1e-12, err_msg=field
                    )
                assert x.surface_distance == pytest.approx(y.surface_distance, abs=1e-14)
                assert x.radius == y.radius
                checked += 1
    assert checked > 100


def test_nullspace_vector_by_qr_equals_the_minors_vector():
    rng = np.random.default_rng(1)
    prev_a = prev_b = None
    for _ in range(300):
        J = rng.normal(size=(6, 7))
        a, b = nullspace_vector(J, prev_a), nullspace_vector_qr(J, prev_b)
        np.testing.assert_allclose(a, b, atol=1e-12)  # same sign convention, same continuity rule
        prev_a, prev_b = (a, b) if rng.random() < 0.5 else (-a, -b)
    M = np.eye(7) + 0.1 * np.ones((7, 7))
    dq = rng.normal(size=7)
    t_a, t_b = nullspace_terms(J, M, dq), nullspace_terms_fast(J, M, dq)
    np.testing.assert_allclose(t_a.N, t_b.N, atol=1e-12)
    assert t_a.inertia == pytest.approx(t_b.inertia, rel=1e-12)
    assert t_a.velocity == pytest.approx(t_b.velocity, abs=1e-12)
    singular = np.vstack([J[:5], J[4]])
    with pytest.raises(ValueError):
        nullspace_vector_qr(singular)


def test_scalar_barrier_row_equals_the_numpy_one():
    rng = np.random.default_rng(2)
    params = BarrierParameters(gamma=2.0, exponent=3, safety_distance=0.05, braking_acceleration=7.0)
    for _ in range(500):
        drho = rng.normal(0.0, 0.2, 3)
        v, a, G = rng.normal(size=3), rng.normal(size=3), rng.normal(size=(3, 2))
        D_s = float(rng.uniform(0.01, 0.3))  # inside and outside the protective sphere
        got, want = braking_barrier(drho, v, a, G, params, D_s), reference_barrier(drho, v, a, G, params, D_s)
        for g, w in zip(got, want, strict=True):
            np.testing.assert_allclose(g, w, rtol=1e-12, atol=1e-13)
    with pytest.raises(ValueError):
        braking_barrier(np.zeros(3), v, a, G, params)


def test_qp_per_row_count_is_exact_and_defaults_g_to_zero():
    """Warm-started QPs of every row count agree with an active-set solver (the padded first
    version without the duality-gap test could stop ~1e-4 short of complementarity here)."""
    rng = np.random.default_rng(3)
    new = WarmStartedQP(np.eye(3), 4)
    feasible = 0
    for _ in range(300):
        k = int(rng.integers(1, 5))
        rows, bounds = rng.normal(size=(k, 3)), rng.normal(size=k)
        a = new.solve(rows, bounds)
        x, _, flag, _ = daqp.solve(np.eye(3), np.zeros(3), rows, bounds, np.full(k, -1e30))
        assert a.ok == (flag == 1)
        if a.ok:
            np.testing.assert_allclose(a.x, x, atol=1e-7)
            feasible += 1
    assert feasible > 200
    rows, bounds = np.array([[1.0, 0.0, 0.0]]), np.array([-1.0])
    assert new.solve(rows, bounds, g=np.array([0.0, 2.0, 0.0])).x[1] == pytest.approx(-2.0, abs=1e-6)
    np.testing.assert_allclose(new.solve(rows, bounds).x, [-1.0, 0.0, 0.0], atol=1e-6)  # g back to 0
    bad = new.solve(np.array([[np.nan, 0.0, 0.0]]), bounds)
    assert not bad.ok and bad.status == "non_finite_input"
    assert new.solve(rows, bounds).ok  # a refused input does not poison the warm start


def test_merged_nullspace_qp_equals_the_full_qp():
    """Merging parallel barrier rows and scaling rows to unit norm leaves the QP's solution."""
    rng = np.random.default_rng(4)
    flt = NullspaceSafetyFilter()
    H = flt.H
    solved = infeasible = 0
    for _ in range(400):
        args, C, u = reduced_problem(rng, flt.params.min_gain)
        res = flt._solve_reduced(*args)
        x, _, flag, _ = daqp.solve(H, np.zeros(2), C, u, np.full(u.shape, -1e30))
        if res.ok:  # whatever is accepted satisfies every original row
            assert np.max(C @ res.x - u) <= flt.params.constraint_tolerance
        if flag == 1:
            assert res.ok, res.status
            np.testing.assert_allclose(res.x, x, atol=1e-6 * max(1.0, np.abs(x).max()))
            solved += 1
        elif not res.ok:
            infeasible += 1
    assert solved > 100 and infeasible > 5
    # rows that z cannot change: dropped when satisfied, infeasible when violated
    ok = flt._solve_reduced([1.0, -2.0], [0.5, 0.2], 0.0, 0.0, 0.5, -1e-3, -0.1, 10.0, 6.0)
    assert ok.ok and ok.x @ [0.5, -1e-3] <= -0.1 + 1e-6
    bad = flt._solve_reduced([1.0], [-0.5], 0.0, 0.0, 0.5, -1e-3, 1.0, 10.0, 6.0)
    assert not bad.ok and bad.status == "primal_infeasible"


def test_cartesian_filter_matches_the_reference_in_a_closed_loop():
    """Same plant loop as the pass-through test file; the reference sees the same inputs."""
    q0 = Q_READY.copy()
    q0[6] = -np.pi / 2
    plant = SimulatedPanda(
        PlantConfig.from_mapping(
            {"q0": q0.tolist(), "seed": 3}, scene={"floor": True, "hold_joints": {7: -1.5708}}
        )
    )
    s = plant.state
    dyn = MODEL.compute(s.q, s.dq, drift=True)
    K = np.array([250.0, 250.0, 250.0, 10.0, 10.0, 10.0])
    nominal = CartesianImpedance(ImpedanceGains(stiffness=K, nullspace_stiffness=0.0, nullspace_damping=0.0))
    p0, quat0 = dyn.position.copy(), quat_from_matrix(dyn.rotation)
    nominal.reset(ImpedanceInputs(s.q, s.dq, dyn, p0, quat0))
    obstacles = (
        MovingObstacle(Sphere("egg", p0 + [0.0, 0.0, -0.12], 0.0)),
        MovingObstacle(Capsule("arm", p0 + [0.1, -0.1, -0.3], p0 + [0.1, 0.1, -0.3], 0.03)),
    )
    target = p0 + np.array([0.0, 0.0, -0.25])
    params = CartesianFilterParameters()
    new, ref = CartesianSafetyFilter(params), ReferenceCartesianFilter(params)
    probe = WarmStartedQP(np.eye(6), params.max_obstacles)
    active = inactive = 0
    for _ in range(1200):
        out = nominal.compute(ImpedanceInputs(s.q, s.dq, dyn, target, quat0))
        inputs = CartesianFilterInputs(s.q, s.dq, dyn, out.tau, s.tau_ext_hat_filtered, obstacles, -out.error)
        a, b = new.compute(inputs), ref.compute(inputs)
        assert (a.active, a.qp_status, a.fallback) == (b.active, b.qp_status, b.fallback)
        np.testing.assert_allclose(a.tau, b.tau, atol=1e-7)
        np.testing.assert_allclose(a.correction, b.correction, atol=1e-7)
        np.testing.assert_allclose(a.h, b.h, rtol=1e-12, atol=1e-12)
        # K', D' = du / dxi, du / dxi_dot (Eqs. 49-51) amplify the QP tolerance by 1 / |dxi|
        np.testing.assert_allclose(a.stiffness, b.stiffness, rtol=1e-7, atol=1e-6)
        np.testing.assert_allclose(a.damping, b.damping, rtol=1e-7, atol=1e-6)
        # the first version's QP solutions are ~1e-6 from exact (no duality-gap test): its bookings
        # differ at that level and accumulate in the tank over the run
        assert a.tank_energy == pytest.approx(b.tank_energy, abs=1e-7)
        assert a.clearance_min == pytest.approx(b.clearance_min, abs=1e-12)
        if a.active:
            active += 1
        else:
            assert a.tau.tobytes() == out.tau.tobytes()  # pass-through, bit for bit
            rows, _, _ = new.barriers(inputs)  # the skipped QP would have returned du = 0
            x = probe.solve(np.array([r.A for r in rows]), np.array([r.b for r in rows])).x
            assert np.max(np.abs(x)) < 1e-8
            inactive += 1
        plant.submit("torque", a.tau)
        s = plant.step()
        dyn = MODEL.compute(s.q, s.dq, drift=True)
    assert active > 100 and inactive > 100
