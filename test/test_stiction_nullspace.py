"""Null-space motion (Paper I Eqs. 15-19): no EE twist to first order; sampled-and-held unit vector."""

import numpy as np
import pytest

from pandahrc.model.dynamics import RobotModel
from pandahrc.stiction.nullspace import (
    NullSpaceMotion,
    NullSpaceSettings,
    nullspace_projector,
    unit_nullspace_vector,
)

Q_EXP1 = np.array([0.0, -0.79, 0.0, -2.36, 0.0, 1.57, 0.0])


@pytest.fixture(scope="module")
def model():
    return RobotModel()


def test_unit_vector_spans_the_null_space(model):
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = Q_EXP1 + rng.uniform(-0.4, 0.4, 7)
        J = model.jacobian(q)
        n = unit_nullspace_vector(J, rng.normal(size=7))
        assert np.linalg.norm(n) == pytest.approx(1.0)
        np.testing.assert_allclose(J @ n, 0.0, atol=1e-12)  # Eq. 15 with Eq. 17: zero twist
        N = nullspace_projector(J)
        np.testing.assert_allclose(N @ n, n, atol=1e-12)  # a fixed point of the projector
        # one-dimensional null space: any dq_a gives +-n
        other = unit_nullspace_vector(J, rng.normal(size=7))
        assert abs(float(n @ other)) == pytest.approx(1.0)


def test_added_nullspace_velocity_leaves_the_ee_twist_unchanged_to_first_order(model):
    """Integrate dq_MPC with and without dq_NS over dt: the EE pose difference is O(dt^2)."""
    q0 = Q_EXP1 + np.array([0.1, 0.2, -0.1, 0.3, 0.1, -0.2, 0.4])
    dq_mpc = np.array([0.3, -0.2, 0.1, 0.25, -0.1, 0.2, 0.15])
    ns = NullSpaceMotion(NullSpaceSettings(alpha=0.5, period=2.0))
    ns.reset(0.0, 2.0)
    dq_ns = ns.compute(0.5, model.jacobian(q0)).dq_ns  # t = T/4: |dq_NS| = alpha
    assert np.linalg.norm(dq_ns) == pytest.approx(0.5)
    J = model.jacobian(q0)
    np.testing.assert_allclose(J @ (dq_mpc + dq_ns), J @ dq_mpc, atol=1e-12)  # same twist (Eq. 15)
    diffs = []
    for dt in (0.02, 0.01, 0.005):
        p_a, R_a = model.ee_pose(q0 + dq_mpc * dt)
        p_b, R_b = model.ee_pose(q0 + (dq_mpc + dq_ns) * dt)
        moved = np.linalg.norm(model.ee_pose(q0 + dq_ns * dt)[0] - model.ee_pose(q0)[0])
        diffs.append(np.linalg.norm(p_a - p_b))
        assert diffs[-1] < 0.1 * np.linalg.norm(dq_ns) * dt  # far below a first-order effect
        assert moved < 0.1 * np.linalg.norm(dq_ns) * dt
    # halving dt quarters the difference: second order
    assert diffs[0] / diffs[1] == pytest.approx(4.0, rel=0.1)
    assert diffs[1] / diffs[2] == pytest.approx(4.0, rel=0.1)


def test_vector_sampled_every_k_ms_and_sine_every_cycle(model):
    ns = NullSpaceMotion(NullSpaceSettings(alpha=3.0, sampling_period=0.005, period=1.0))
    ns.reset(0.0, 10.0)
    q = Q_EXP1.copy()
    sampled, scales = [], []
    for k in range(20):
        t = k * 1e-3
        due = ns.due(t)
        out = ns.compute(t, model.jacobian(q))
        assert out.sampled == due
        sampled.append(out.sampled)
        scales.append(out.scale)
        q = q + out.dq_ns * 1e-3
    assert [i for i, s in enumerate(sampled) if s] == [0, 5, 10, 15]
    np.testing.assert_allclose(scales, 3.0 * np.sin(2 * np.pi * np.arange(20) * 1e-3))  # Eq. 18


def test_sign_stays_continuous_and_first_sample_follows_initial_direction(model):
    ns = NullSpaceMotion(NullSpaceSettings(alpha=1.0, period=1.0))
    ns.reset(0.0, 1.0)
    q = Q_EXP1.copy()
    prev = None
    for k in range(300):
        out = ns.compute(k * 1e-3, model.jacobian(q))
        if prev is None:
            assert out.unit[2] > 0.0  # dq_a = e_3 picks joint 3 positive
        else:
            assert float(out.unit @ prev) > 0.99
        prev = out.unit
        q = q + 3.0 * out.unit * 1e-3  # move along the self-motion manifold fast


def test_drift_grows_with_the_sampling_period(model):
    """Exp. 1 in miniature (kinematic): holding n longer drifts the EE further."""
    drifts = []
    p0, _ = model.ee_pose(Q_EXP1)
    for k in (0.001, 0.01):
        ns = NullSpaceMotion(NullSpaceSettings(alpha=3.0, sampling_period=k, period=1.0))
        ns.reset(0.0, 1.0)
        q = Q_EXP1.copy()
        for i in range(1000):
            t = i * 1e-3
            J = model.jacobian(q) if ns.due(t) else None
            q = q + ns.compute(t, J).dq_ns * 1e-3
        drifts.append(np.linalg.norm(model.ee_pose(q)[0] - p0))
    assert drifts[1] > 5.0 * drifts[0]


def test_invalid_settings_refused():
    with pytest.raises(ValueError, match="alpha"):
        NullSpaceMotion(NullSpaceSettings(alpha=-1.0))
    with pytest.raises(ValueError, match="1 ms"):
        NullSpaceMotion(NullSpaceSettings(alpha=1.0, sampling_period=1e-4))
    ns = NullSpaceMotion(NullSpaceSettings(alpha=1.0))
    ns.reset(0.0, 1.0)
    with pytest.raises(ValueError, match="Jacobian"):
        ns.compute(0.0, None)


def test_the_solve_branch_is_the_closed_form_and_a_singular_jacobian_takes_the_svd(model):
    rng = np.random.default_rng(11)
    for _ in range(20):  # well conditioned: bit for bit dq_a - J^T (J J^T)^-1 J dq_a, normalised
        J = model.jacobian(Q_EXP1 + rng.uniform(-0.4, 0.4, 7))
        a = rng.normal(size=7)
        v = a - J.T @ np.linalg.solve(J @ J.T, J @ a)
        np.testing.assert_array_equal(unit_nullspace_vector(J, a), v / float(np.linalg.norm(v)))
    J = model.jacobian(Q_EXP1)
    J[5] = J[4]  # rank 5: J J^T singular, the 6x6 solve would be meaningless
    a = rng.normal(size=7)
    v = nullspace_projector(J) @ a
    np.testing.assert_array_equal(unit_nullspace_vector(J, a), v / float(np.linalg.norm(v)))
