"""Predictive FOH model of the triple integrator (Paper I Eqs. 5-9) against exact integration."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from pandahrc.stiction.foh import foh_model, foh_step, state_within
from pandahrc.stiction.plan import JointPlan

A_C = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
B_C = np.array([0.0, 0.0, 1.0])


def _integrate(x0, u0, u1, h, tau):
    """Continuous triple integrator under the jerk ramp u0 -> u1 over h, integrated to tau by RK45."""

    def f(t, x):
        return A_C @ x + B_C * (u0 + (u1 - u0) * t / h)

    sol = solve_ivp(f, (0.0, tau), x0, rtol=1e-12, atol=1e-14, method="DOP853")
    return sol.y[:, -1]


@pytest.mark.parametrize("h", [0.004, 0.1, 0.4])
def test_foh_step_equals_exact_integration(h):
    rng = np.random.default_rng(1)
    for _ in range(5):
        x0 = rng.normal(size=3)
        u0, u1 = rng.normal(scale=5.0, size=2)
        exact = _integrate(x0, u0, u1, h, h)
        got = foh_step(foh_model(h), x0, u0, u1)
        np.testing.assert_allclose(got, exact, rtol=1e-10, atol=1e-13)


def test_matrices_equal_augmented_exponential():
    """Phi, Gamma, Gamma1 from the exponential of the system augmented with jerk and its slope."""
    h = 0.23
    aug = np.zeros((5, 5))
    aug[:3, :3] = A_C
    aug[2, 3] = 1.0  # ddq' = jerk
    aug[3, 4] = 1.0  # jerk' = slope (constant)
    E = expm(aug * h)
    m = foh_model(h)
    np.testing.assert_allclose(m.Phi, E[:3, :3], atol=1e-14)
    np.testing.assert_allclose(m.Gamma, E[:3, 3], atol=1e-14)
    # the slope state multiplies (u1 - u0) / h
    np.testing.assert_allclose(m.Gamma1, E[:3, 4], atol=1e-14)


def test_standard_form_reproduces_eq5():
    """Eqs. 7-9 with zeta = x - D u give the same x sequence as Eq. 5."""
    h = 0.05
    m = foh_model(h)
    rng = np.random.default_rng(2)
    u = rng.normal(size=21)
    x = rng.normal(size=3)
    zeta = x - m.D * u[0]
    for k in range(20):
        x = foh_step(m, x, u[k], u[k + 1])
        zeta = m.A @ zeta + m.B * u[k]
        np.testing.assert_allclose(zeta + m.D * u[k + 1], x, rtol=1e-12, atol=1e-12)


def test_state_inside_interval_and_plan_sampling_are_exact():
    h = 0.2
    rng = np.random.default_rng(3)
    x0 = rng.normal(size=(3, 1))
    u0, u1 = rng.normal(size=1), rng.normal(size=1)
    for tau in (0.0, 0.013, 0.1, 0.2):
        exact = _integrate(x0[:, 0], u0[0], u1[0], h, tau) if tau > 0 else x0[:, 0]
        np.testing.assert_allclose(state_within(x0, u0, u1, h, tau)[:, 0], exact, rtol=1e-10, atol=1e-13)
    # a multi-node plan: sampling at 1 kHz, the velocity integrates to the position
    u = rng.normal(size=(6, 7))
    u[-1] = 0.0
    plan = JointPlan.from_inputs(0.0, h, rng.normal(size=(3, 7)), u, np.zeros(7))
    ts = np.arange(0.0, plan.t_final + 1e-9, 1e-4)
    q = np.array([plan.sample(t).q for t in ts])
    dq = np.array([plan.sample(t).dq for t in ts])
    trapezoid = q[0] + np.concatenate([np.zeros((1, 7)), np.cumsum(0.5 * (dq[1:] + dq[:-1]) * 1e-4, axis=0)])
    np.testing.assert_allclose(trapezoid, q, atol=1e-6)
    np.testing.assert_allclose(plan.sample(plan.t_final + 1.0).q, plan.x[-1, 0])


def test_invalid_period_refused():
    with pytest.raises(ValueError, match="positive"):
        foh_model(0.0)
