"""The MPVI law: torque shell, baseline comparison, infeasible-QP fallback, parameter refusal."""

import math

import numpy as np
import pytest

from pandahrc.control.cartesian_impedance import CartesianImpedance, ImpedanceInputs
from pandahrc.control.orientation import quat_from_matrix
from pandahrc.experiments.mpvi.start_posture import ee_start_configuration
from pandahrc.geometry import Sphere
from pandahrc.model.dynamics import RobotModel
from pandahrc.mpvi import (
    MpviController,
    MpviInputs,
    MpviParameters,
    OneStepController,
    PathReference,
    QpStatus,
)
from pandahrc.mpvi.controller import impedance_gains, orientation_of
from pandahrc.mpvi.impedance_model import modal_model, translational_mobility
from pandahrc.mpvi.problem import MpviProblem
from pandahrc.mpvi.torque import ImpedanceTorque
from pandahrc.plant.simulated_panda import PlantConfig, SimulatedPanda
from pandahrc.safety.one_step import compliance_realization, one_step_constraint, one_step_correction

OBSTACLE = Sphere("obstacle", [0.4, 0.0, 0.45], 0.0)
RHO0 = np.array([0.358, -0.2, 0.395])


@pytest.fixture(scope="module")
def model():
    return RobotModel()


@pytest.mark.parametrize("compiled", [True, False])
def test_torque_shell_equals_the_cartesian_impedance_law(model, compiled):
    rng = np.random.default_rng(0)
    gains = impedance_gains(MpviParameters())
    reference, shell = CartesianImpedance(gains), ImpedanceTorque(gains, compiled=compiled)
    q0 = ee_start_configuration(model, RHO0)
    dyn0 = model.compute(q0, np.zeros(7))
    qd = orientation_of(dyn0)
    reference.reset(ImpedanceInputs(q0, np.zeros(7), dyn0, dyn0.position, qd))
    shell.reset(q0, qd)
    for _ in range(50):
        q, dq = q0 + rng.normal(size=7) * 0.05, rng.normal(size=7) * 0.3
        dyn = model.compute(q, dq)
        p_d, v_d, ff = dyn.position + rng.normal(size=3) * 0.02, rng.normal(size=3) * 0.05, rng.normal(size=3)
        ref = reference.compute(
            ImpedanceInputs(q, dq, dyn, p_d, qd, twist_d=np.r_[v_d, 0, 0, 0], force_ff=np.r_[ff, 0, 0, 0])
        )
        tau, F = shell.compute(q, dq, dyn.J, dyn.position, dyn.rotation, dyn.coriolis, p_d, v_d, ff)
        np.testing.assert_allclose(F, ref.force, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(tau, ref.tau, rtol=1e-10, atol=1e-10)


def test_compiled_torque_shell_accepts_any_layout_and_falls_back_near_pi(model):
    """Fortran-ordered, read-only and strided inputs give the numpy result; an orientation error
    near pi (1 + tr E <= 0.04) is left to the quaternion path."""
    gains = impedance_gains(MpviParameters())
    q0 = ee_start_configuration(model, RHO0)
    dq = np.linspace(-0.2, 0.3, 7)
    dyn = model.compute(q0, dq)
    flipped = dyn.rotation @ np.diag([1.0, -1.0, -1.0])  # rotated by pi about x: 1 + tr E = 0
    for R_d in (dyn.rotation, flipped):
        qd = quat_from_matrix(R_d)
        compiled, plain = ImpedanceTorque(gains), ImpedanceTorque(gains, compiled=False)
        compiled.reset(q0 - 0.01, qd)
        plain.reset(q0 - 0.01, qd)
        J = np.asfortranarray(dyn.J)
        p_d = np.repeat(dyn.position + 0.01, 2)[::2]  # strided
        v_d = np.full(3, 0.02)
        v_d.flags.writeable = False
        args = (q0, dq, J, dyn.position, np.asfortranarray(dyn.rotation), dyn.coriolis, p_d, v_d, np.ones(3))
        for _ in range(3):  # the rate limit's history too
            tau_c, F_c = compiled.compute(*args)
            tau_p, F_p = plain.compute(*args)
            np.testing.assert_allclose(F_c, F_p, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(tau_c, tau_p, rtol=1e-12, atol=1e-12)


def _double_integrator(correction, n=1000, dt=0.01, k=1.0, gamma=1.5):
    """Sec. 5 set-up; ``correction(rho, v, ref_p, ref_v) -> du``; returns path, corrections, min h."""
    d = 1.0 / gamma
    ref = PathReference.linear_ramp(np.zeros(2), np.array([4.0, 4.0]), 10.0)
    c, R = np.array([2.0, 1.5]), 0.5
    rho, v = np.zeros(2), np.zeros(2)
    path, corrections, min_h = [], [], math.inf
    for i in range(n):
        rp, rv = ref.sample(i * dt + 0.1 * np.arange(11))
        du = correction(rho, v, rp, rv)
        u = k * (rp[0] - rho) + d * (rv[0] - v) + du
        path.append(rho.copy())
        corrections.append(np.linalg.norm(du))
        min_h = min(min_h, float(np.linalg.norm(rho - c) - R))
        rho, v = rho + v * dt + 0.5 * u * dt * dt, v + u * dt
    return np.array(path), np.array(corrections), min_h


def test_mpvi_acts_earlier_than_the_one_step_baseline_on_the_double_integrator():
    gamma, k, d = 1.5, 1.0, 1.0 / 1.5
    problem = MpviProblem(2, 10, 0.1, 1, gamma=gamma)
    modal = modal_model(np.eye(2), k, d)
    c, R = np.array([[2.0, 1.5]]), np.array([0.5])
    zeros = np.zeros((10, 2))
    mpvi = lambda rho, v, rp, rv: problem.solve(modal, rho, v, rp, rv, zeros, c, R, None).correction  # noqa: E731

    def one_step(rho, v, rp, rv):
        nominal = k * (rp[0] - rho) + d * (rv[0] - v)
        return one_step_correction(rho, v, np.eye(2), nominal, c, R, gamma, 10.0, 1)[0]

    free, _, _ = _double_integrator(lambda *a: np.zeros(2))
    p_mpvi, du_mpvi, h_mpvi = _double_integrator(mpvi)
    p_one, du_one, h_one = _double_integrator(one_step)
    assert h_mpvi >= 0.0 and h_one >= -1e-3
    first_mpvi = int(np.argmax(du_mpvi > 1e-6))
    first_one = int(np.argmax(du_one > 1e-6))
    assert 0 < first_mpvi < first_one - 50  # MPVI anticipates the obstacle by more than 0.5 s
    assert np.linalg.norm(p_mpvi[-1] - free[-1]) < 0.05 and np.linalg.norm(p_one[-1] - free[-1]) < 0.05


def test_short_robot_run_mpvi_vs_baseline(model):
    start = RHO0 + np.array([0.03, 0.15, 0.03])  # the obstacle is met within ~1 s
    end = RHO0 + np.array([0.1, 0.5, 0.1])
    ref = PathReference.linear_ramp(start, end, 7.0)
    q0 = ee_start_configuration(model, start)
    runs = {}
    for name, law in (
        ("free", MpviController(MpviParameters())),
        ("mpvi", MpviController(MpviParameters(obstacles=(OBSTACLE,)))),
        ("one_step", OneStepController(MpviParameters(obstacles=(OBSTACLE,), baseline_realization="force"))),
    ):
        plant = SimulatedPanda(PlantConfig(q0=q0, seed=1))
        s = plant.state
        dyn = model.compute(s.q, s.dq)
        qd = orientation_of(dyn)
        law.reset(MpviInputs(s.q, s.dq, dyn, 0.0, ref, qd, np.zeros(3)))
        statuses, ps = set(), []
        for k in range(2500):
            dyn = model.compute(s.q, s.dq)
            out = law.compute(MpviInputs(s.q, s.dq, dyn, k * 1e-3, ref, qd, s.wrench_ext_hat[:3]))
            plant.submit("torque", out.tau)
            s = plant.step()
            statuses.add(out.status)
            ps.append(dyn.position)
        assert law.fallbacks == 0 and not s.current_errors
        ps = np.array(ps)
        runs[name] = (ps, float(np.min(np.linalg.norm(ps - OBSTACLE.center, axis=1)) - 0.05), statuses)
    assert runs["free"][1] < 0.0  # the unperturbed impedance path enters the safety sphere
    assert runs["mpvi"][1] >= 0.0  # MPVI: no violation
    assert runs["one_step"][1] >= -1e-3  # Paper IV's filter has no margin for model error
    assert runs["mpvi"][2] == {QpStatus.SOLVED, QpStatus.UNCONSTRAINED}
    assert runs["one_step"][2] == {QpStatus.ONE_STEP}
    mae = {
        k: float(np.mean(np.linalg.norm(runs[k][0] - runs["free"][0], axis=1))) for k in ("mpvi", "one_step")
    }
    assert mae["mpvi"] < mae["one_step"], mae


def test_infeasible_qp_falls_back_to_the_one_step_filter_and_counts(model):
    # the EE 2 mm outside the sphere, moving at 0.5 m/s straight at it; corrections bounded to 0.5 N
    n = np.array([0.0, -1.0, 0.0])
    target = OBSTACLE.center + (0.05 + 0.002) * n
    q = ee_start_configuration(model, target)
    J = model.jacobian(q)
    dq = np.linalg.pinv(J) @ np.r_[-0.5 * n, 0.0, 0.0, 0.0]
    dyn = model.compute(q, dq)
    ref = PathReference.fixed(OBSTACLE.center)  # the reference pulls into the obstacle
    params = MpviParameters(obstacles=(OBSTACLE,), max_correction=0.5)
    law = MpviController(params)
    qd = orientation_of(dyn)
    law.reset(MpviInputs(q, dq, dyn, 0.0, ref, qd, np.zeros(3)))
    out = law.compute(MpviInputs(q, dq, dyn, 0.0, ref, qd, np.zeros(3)))
    assert out.status in (QpStatus.INFEASIBLE, QpStatus.NOT_CONVERGED)
    assert out.fallbacks == 1 and law.fallbacks == 1
    # the command is Paper IV's 1-step filter, computed independently here
    rho, v = dyn.position, dyn.J[:3] @ dq
    W = translational_mobility(dyn.M, dyn.J)
    nominal = out.force_reference[:3]
    A, b, _ = one_step_constraint(rho, v, W, OBSTACLE.center, 0.05, params.gamma, 10.0, 1)
    assert A @ nominal > b  # the reference impedance force alone would violate it
    np.testing.assert_allclose(
        out.correction, (nominal - (A @ nominal - b) / (A @ A) * A) - nominal, rtol=1e-9
    )
    assert A @ out.force[:3] <= b + 1e-9  # the command satisfies the 1-step constraint
    np.testing.assert_allclose(out.force[:3], out.force_reference[:3] + out.correction, atol=1e-12)


def test_parameter_refusal_gives_reasons_and_changes_nothing():
    bad = MpviParameters(
        horizon=0, q_position=-1.0, r_input=-0.1, safety_distance=0.0, predictor="cubic", gamma=-5.0
    )
    reasons = bad.validate()
    for expected in (
        "horizon must be an integer >= 1",
        "q_position must be >= 0",
        "r_input must be >= 0",
        "safety_distance D_s must be > 0",
        "predictor must be one of",
        "gamma must be > 0",
    ):
        assert any(expected in r for r in reasons), (expected, reasons)
    assert MpviParameters().validate() == []
    with pytest.raises(ValueError, match="horizon"):
        MpviController(MpviParameters(horizon=0))
    law = MpviController(MpviParameters(obstacles=(OBSTACLE,)))
    problem = law._problem
    with pytest.raises(ValueError, match="D_s"):
        law.reconfigure(law.params.with_changes(safety_distance=-0.1))
    assert law.params.safety_distance == 0.05 and law._problem is problem  # nothing changed
    law.reconfigure(law.params.with_changes(gamma=10.0))  # same dimensions: same QP, new gamma
    assert law._problem is problem and problem.gamma == 10.0
    law.reconfigure(law.params.with_changes(horizon=5))  # new dimensions: a new QP, swapped in
    assert law._problem is not problem and law._problem.horizon == 5 and law.params.horizon == 5


def test_compliance_realization_clips_to_what_a_diagonal_impedance_can_produce():
    K, D = 150.0, 24.5
    du = np.array([5.0, -5.0, 3.0])
    # no error and no velocity on any axis: nothing can be added (Eq. 51 has nothing to scale)
    np.testing.assert_array_equal(compliance_realization(du, np.zeros(3), np.zeros(3), K, D), np.zeros(3))
    # x: error +0.01 m -> dK e in [(0.05 - 1) K e, 9 K e] = [-1.425, 13.5] N; y: velocity -0.1 m/s (e_dot)
    # -> dD e_dot in [9 D (-0.1), 0] = [-22.05, 0] N; z: both error and velocity of opposite signs
    e_p, e_v = np.array([0.01, 0.0, 0.01]), np.array([0.0, -0.1, -0.1])
    out = compliance_realization(np.array([-5.0, -30.0, 3.0]), e_p, e_v, K, D, max_factor=10.0)
    np.testing.assert_allclose(out, [(0.05 - 1.0) * K * 0.01, 9.0 * D * -0.1, 3.0])
    # a representable correction passes unchanged, and the clip is the configured bound
    np.testing.assert_array_equal(compliance_realization(du, e_p, -e_v, K, D), [5.0, 0.0, 3.0])
    assert compliance_realization(np.array([100.0, 0, 0]), e_p, e_v, K, D, max_factor=2.0)[0] == K * 0.01


@pytest.mark.parametrize("feedforward", [False, True])
def test_reference_behaviour_predicts_the_free_closed_loop(model, feedforward):
    """X^r (Eq. 47) with the law's damping (Eq. 7, or fed-forward velocity) predicts the robot 1 s ahead."""
    start = RHO0
    ref = PathReference.linear_ramp(start, start + np.array([0.1, 0.5, 0.1]), 10.0)
    far = Sphere("far", [2.0, 2.0, 2.0], 0.0)  # an obstacle that never matters: the QP path runs
    law = MpviController(MpviParameters(obstacles=(far,), reference_velocity_feedforward=feedforward))
    plant = SimulatedPanda(PlantConfig(q0=ee_start_configuration(model, start), seed=2))
    s = plant.state
    dyn = model.compute(s.q, s.dq)
    qd = orientation_of(dyn)
    law.reset(MpviInputs(s.q, s.dq, dyn, 0.0, ref, qd, np.zeros(3)))
    predicted, positions = None, []
    for k in range(3000):
        dyn = model.compute(s.q, s.dq)
        out = law.compute(MpviInputs(s.q, s.dq, dyn, k * 1e-3, ref, qd, s.wrench_ext_hat[:3]))
        if k == 1500:
            predicted = law._last_reference.copy()  # rho^r at 1.6, 1.7, ..., 2.5 s
        positions.append(dyn.position)
        plant.submit("torque", out.tau)
        s = plant.step()
    actual = np.array(positions)[1500 + 100 * np.arange(1, 11)]
    lag = np.linalg.norm(actual - ref.sample(1.5 + 0.1 * np.arange(1, 11))[0], axis=1)
    error = np.linalg.norm(predicted - actual, axis=1)
    # what remains is the plant's friction the impedance model does not know (~3 mm after 1 s)
    assert np.max(error) < 5e-3
    if not feedforward:
        # Eq. 7 lags the ramp by D v / K = 8.5 mm (+ friction): the known input -D rho_d_dot of the
        # error dynamics is in the prediction, which is twice as close as "on the reference"
        assert np.min(lag) > 8e-3 and np.max(error) < 0.5 * np.min(lag)
