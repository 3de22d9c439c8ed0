"""IRLC core (Paper III Sec. 3): update law Eq. 13 vs its closed form Eq. 17, Eq. 14, V^i and dV^i."""

from __future__ import annotations

import numpy as np
import pytest

from pandahrc.learning.cartesian_dynamics import CartesianDynamics, CartesianTerms
from pandahrc.learning.convergence import condition_margins, conditions_along, performance_change_model
from pandahrc.learning.irlc import (
    IrlcGains,
    IterationSignals,
    closed_form_reference,
    irlc_update,
    performance_index,
    performance_index_change,
    zeta_signal,
)
from pandahrc.learning.pose_trajectory import (
    PoseChart,
    PoseTrajectory,
    rotation_exp,
    rotation_log,
    time_derivative,
)

H = 1e-3


def _random_signals(rng: np.random.Generator, n: int, count: int) -> list[IterationSignals]:
    out = []
    for _ in range(count):
        xi = rng.normal(size=(n, 6))
        out.append(IterationSignals(xi, rng.normal(size=(n, 6))))
    return out


@pytest.mark.parametrize("reference_velocity", [True, False])
def test_update_law_eq13_equals_closed_form_eq17(reference_velocity: bool) -> None:
    rng = np.random.default_rng(3)
    gains = IrlcGains(reference_velocity=reference_velocity)
    n = 200
    xi_R = np.cumsum(rng.normal(size=(n, 6)), axis=0) * 1e-3
    executions = _random_signals(rng, n, 5)
    xi_d = xi_R.copy()  # xi_d^0 = xi_R
    for k, sig in enumerate(executions, start=1):
        xi_d = irlc_update(gains, xi_d, xi_R, sig)
        closed = closed_form_reference(gains, xi_R, executions[:k])
        np.testing.assert_allclose(xi_d, closed, rtol=0, atol=1e-12)
    assert not np.allclose(xi_d, xi_R)


def test_update_law_gain_and_error_sign() -> None:
    gains = IrlcGains()
    n = 50
    xi_R = np.zeros((n, 6))
    xi = np.full((n, 6), -0.01)  # the robot lags 1 cm / 10 mrad behind a resting reference
    new = irlc_update(gains, xi_R, xi_R, IterationSignals(xi, np.zeros((n, 6))))
    expected = gains.beta * gains.damping / gains.stiffness * gains.position_gain * 0.01
    np.testing.assert_allclose(new[0], expected, rtol=1e-12)
    assert np.all(new > 0.0)  # the reference moves toward where the robot fell short


def test_eq14_upsilon_and_parameter_checks() -> None:
    g = IrlcGains()
    np.testing.assert_allclose(g.upsilon, g.stiffness - g.damping * g.position_gain)
    np.testing.assert_allclose(g.position_gain, (g.stiffness - g.upsilon) / g.damping)  # Eq. 14
    with pytest.raises(ValueError, match="R"):
        IrlcGains(position_gain=[2.5, -1.0])
    with pytest.raises(ValueError, match="beta"):
        IrlcGains(beta=2.0)
    with pytest.raises(ValueError, match="K and D"):
        IrlcGains(stiffness=[0.0, 15.0])


def test_chart_round_trip() -> None:
    rng = np.random.default_rng(0)
    R0 = rotation_exp(np.array([0.3, -0.2, 1.0]))
    chart = PoseChart(R0)
    for _ in range(20):
        phi = rng.normal(size=3) * 0.5
        p = rng.normal(size=3)
        pos, quat = chart.to_pose(np.concatenate([p, phi]))
        np.testing.assert_allclose(chart.to_vector(pos, quat), np.concatenate([p, phi]), atol=1e-9)
    np.testing.assert_allclose(rotation_log(rotation_exp(np.array([0.0, 0.0, 3.0]))), [0, 0, 3.0], atol=1e-9)


def _min_jerk(n: int, start: float, stop: float, t0: float, t1: float) -> np.ndarray:
    t = np.arange(n) * H
    s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    return start + (stop - start) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def _msd_execute(
    xi_d: np.ndarray, mass: np.ndarray, gains: IrlcGains, coulomb: float = 0.0
) -> IterationSignals:
    """Decoupled mass-spring-damper impedance per DOF: m x'' = K (x_d - x) - D x' - F_c sign(x')."""
    n = xi_d.shape[0]
    x = np.empty_like(xi_d)
    x[0] = xi_d[0]
    v = np.zeros(6)
    K, D = gains.stiffness, gains.damping
    for k in range(n - 1):
        f = K * (xi_d[k] - x[k]) - D * v - coulomb * np.tanh(v / 1e-3)
        v = v + H * f / mass  # semi-implicit Euler at 1 ms
        x[k + 1] = x[k] + H * v
    return IterationSignals(x, time_derivative(x))


@pytest.mark.parametrize("coulomb", [0.0, 0.5])
def test_performance_index_decreases_on_mass_spring_damper(coulomb: float) -> None:
    gains = IrlcGains()
    n = 4000
    xi_R = np.zeros((n, 6))
    xi_R[:, 0] = _min_jerk(n, 0.0, 0.15, 0.2, 1.6)
    xi_R[:, 2] = _min_jerk(n, 0.0, -0.08, 1.0, 2.4)
    xi_R[:, 4] = _min_jerk(n, 0.0, 0.05, 0.5, 2.0)
    mass = np.array([12.5, 12.0, 6.5, 0.5, 0.7, 1.6])  # the Panda's Cartesian inertia diagonal here
    dxi_R = time_derivative(xi_R)
    xi_d = xi_R.copy()
    values, errors, zetas, err_signals = [], [], [], []
    for _ in range(6):
        sig = _msd_execute(xi_d, mass, gains, coulomb)
        zeta = zeta_signal(gains, xi_R, sig.xi, sig.dxi, dxi_R)
        values.append(performance_index(gains, zeta))
        errors.append(float(np.sqrt(np.mean((xi_R - sig.xi) ** 2))))
        zetas.append(zeta)
        err_signals.append(xi_R - sig.xi)
        xi_d = irlc_update(gains, xi_d, xi_R, sig, dxi_R)
    assert all(b < a for a, b in zip(values, values[1:], strict=False)), values
    assert errors[-1] < 0.5 * errors[0]
    for i in range(5):
        assert performance_index_change(gains, zetas[i], zetas[i + 1]) == pytest.approx(
            values[i + 1] - values[i], rel=1e-9
        )
    if coulomb == 0.0:
        # linear, time-invariant plant with C_xi = 0: the error dynamics (23) hold, so Eq. 24 is dV
        terms = [CartesianTerms(np.diag(mass), np.zeros((6, 6)))] * (n // 10)
        for i in range(3):
            model = performance_change_model(
                gains, zetas[i], zetas[i + 1], err_signals[i], err_signals[i + 1], terms, 10, H
            )
            assert model == pytest.approx(values[i + 1] - values[i], rel=0.05)


def test_convergence_conditions_per_dof_scalar_case() -> None:
    gains = IrlcGains()
    m = 12.5
    terms = CartesianTerms(np.diag([m, m, m, 1.0, 1.0, 1.0]), np.zeros((6, 6)))
    margins = condition_margins(gains, terms)
    g1_t = (2 - 0.5) * 50 - 2 * 2.5 * m
    g2_t = (2 - 0.5) * 50 + 2 * (150 - 125) / 2.5
    coupling_t = abs((150 - 125) / 2.5 - 2.5 * m)
    g1_r = (2 - 0.5) * 10 - 2 * 0.92 * 1.0
    assert margins.g_e1 == pytest.approx(min(g1_t, g1_r))
    assert margins.g_e2 == pytest.approx(min(g2_t, (2 - 0.5) * 10 + 2 * (15 - 9.2) / 0.92))
    assert margins.slack20 <= np.sqrt(g1_t * g2_t) - coupling_t + 1e-12
    assert margins.holds
    heavy = CartesianTerms(np.diag([16.0, m, m, 1.0, 1.0, 1.0]), np.zeros((6, 6)))
    assert not condition_margins(gains, heavy).holds  # (18): 75 - 5 * 16 < 0
    along = conditions_along(gains, [terms, heavy, terms])
    assert not along.holds and along.fraction == pytest.approx(2 / 3)


def test_cartesian_terms_match_joint_space_energy() -> None:
    """Eq. 3: x^T M_xi x = dq^T M dq for dq = J^-1 x (6-DOF, joint 7 held)."""
    cd = CartesianDynamics(held=(6,))
    q = np.array([0.1, -0.6, 0.2, -2.2, 0.1, 1.7, 1.5708])
    dq = np.array([0.2, -0.1, 0.3, 0.2, -0.2, 0.1, 0.0])
    t = cd.compute(q, dq)
    dyn = cd.model.compute(q, dq)
    x = dyn.J[:, :6] @ dq[:6]
    assert x @ t.M_xi @ x == pytest.approx(dq[:6] @ dyn.M[:6, :6] @ dq[:6], rel=1e-9)
    assert np.allclose(t.M_xi, t.M_xi.T)
    assert np.all(np.linalg.eigvalsh(t.M_xi) > 0)  # property (6)


def test_pose_trajectory_resampling_keeps_timing() -> None:
    t = np.array([0.0, 0.004, 0.008, 0.012])
    p = np.column_stack([t * 10.0, np.zeros(4), np.zeros(4)])
    q = np.tile([0.0, 0.0, 0.0, 1.0], (4, 1))
    traj = PoseTrajectory.from_samples(t + 5.0, p, q)
    assert len(traj) == 13 and traj.t0 == pytest.approx(5.0)
    np.testing.assert_allclose(traj.xi[:, 0], np.arange(13) * 1e-3 * 10.0, atol=1e-12)
