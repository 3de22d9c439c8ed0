"""The impedance law computes exactly tau = J^T(-K e - D J dq) + null-space + C dq, rate-limited."""

import numpy as np

from pandahrc.control import CartesianImpedance, ImpedanceGains, ImpedanceInputs
from pandahrc.control.cartesian_impedance import damped_pinv
from pandahrc.control.orientation import matrix_from_quat, orientation_error, quat_from_matrix
from pandahrc.model import RobotModel
from pandahrc.model.limits import Q_READY


def test_force_is_minus_k_e_minus_d_twist():
    model = RobotModel()
    q, dq = Q_READY.copy(), np.array([0.1, -0.1, 0.05, 0.1, 0.0, 0.2, -0.1])
    dyn = model.compute(q, dq)
    K = np.array([300.0, 200.0, 100.0, 20.0, 10.0, 5.0])
    law = CartesianImpedance(ImpedanceGains(stiffness=K, nullspace_stiffness=0.0, delta_tau_max=1e9))
    pd = dyn.position + np.array([0.01, -0.02, 0.03])
    qd = quat_from_matrix(dyn.rotation)
    law.reset(ImpedanceInputs(q, dq, dyn, pd, qd))
    out = law.compute(ImpedanceInputs(q, dq, dyn, pd, qd))
    twist = dyn.J @ dq
    expected_F = -K * np.r_[dyn.position - pd, 0, 0, 0] - 2 * np.sqrt(K) * twist
    np.testing.assert_allclose(out.force, expected_F, atol=1e-12)
    np.testing.assert_allclose(out.tau_task, dyn.J.T @ expected_F, atol=1e-12)
    projector = np.eye(7) - dyn.J.T @ damped_pinv(dyn.J.T, 0.2)
    np.testing.assert_allclose(out.tau_nullspace, projector @ (-0.0 * dq), atol=1e-12)
    np.testing.assert_allclose(out.tau, out.tau_task + dyn.coriolis, atol=1e-12)


def test_rate_limit_starts_from_zero_torque():
    model = RobotModel()
    q = Q_READY.copy()
    dyn = model.compute(q, np.zeros(7))
    law = CartesianImpedance(ImpedanceGains(delta_tau_max=1.0))
    pd = dyn.position + np.array([0.2, 0, 0])
    qd = quat_from_matrix(dyn.rotation)
    law.reset(ImpedanceInputs(q, np.zeros(7), dyn, pd, qd))
    out1 = law.compute(ImpedanceInputs(q, np.zeros(7), dyn, pd, qd))
    assert np.max(np.abs(out1.tau)) <= 1.0 + 1e-12
    out2 = law.compute(ImpedanceInputs(q, np.zeros(7), dyn, pd, qd))
    assert np.max(np.abs(out2.tau - out1.tau)) <= 1.0 + 1e-12


def test_orientation_error_small_rotation_and_sign_flip():
    R = np.eye(3)
    angle = 0.02
    qd = np.array([np.sin(angle / 2), 0.0, 0.0, np.cos(angle / 2)])  # desired: +x rotation
    e = orientation_error(R, qd)
    np.testing.assert_allclose(e, [-np.sin(angle / 2), 0, 0], atol=1e-12)
    np.testing.assert_allclose(orientation_error(R, -qd), e, atol=1e-12)  # double cover
    np.testing.assert_allclose(matrix_from_quat(quat_from_matrix(matrix_from_quat(qd))), matrix_from_quat(qd))


def test_nullspace_torque_equals_the_damped_projector():
    model = RobotModel()
    rng = np.random.default_rng(3)
    q = Q_READY + rng.normal(0.0, 0.2, 7)
    dq = rng.normal(0.0, 0.3, 7)
    dyn = model.compute(q, dq)
    law = CartesianImpedance(ImpedanceGains(nullspace_stiffness=5.0, delta_tau_max=1e9))
    qd = quat_from_matrix(dyn.rotation)
    law.reset(ImpedanceInputs(Q_READY, dq, dyn, dyn.position, qd))
    out = law.compute(ImpedanceInputs(q, dq, dyn, dyn.position, qd))
    projector = np.eye(7) - dyn.J.T @ damped_pinv(dyn.J.T, 0.2)
    expected = projector @ (5.0 * (Q_READY - q) - 2 * np.sqrt(5.0) * dq)
    np.testing.assert_allclose(out.tau_nullspace, expected, atol=1e-10)


def test_desired_nullspace_velocity_drives_the_posture_damper():
    """tau_n = N (k_n (q_n - q) + d_n (dq_n - dq)): at q = q_n, dq = 0 it is N d_n dq_n exactly."""
    model = RobotModel()
    q = Q_READY.copy()
    dyn = model.compute(q, np.zeros(7))
    gains = ImpedanceGains(stiffness=np.zeros(6), nullspace_stiffness=9.0, delta_tau_max=1e9)
    law = CartesianImpedance(gains)
    pd, qd = dyn.position.copy(), quat_from_matrix(dyn.rotation)
    law.reset(ImpedanceInputs(q, np.zeros(7), dyn, pd, qd))
    v = np.array([0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    out = law.compute(ImpedanceInputs(q, np.zeros(7), dyn, pd, qd, q_nullspace=q, dq_nullspace=v))
    projector = np.eye(7) - dyn.J.T @ damped_pinv(dyn.J.T, 0.2)
    np.testing.assert_allclose(out.tau_nullspace, projector @ (6.0 * v), atol=1e-12)  # d_n = 2 sqrt(9)
    assert np.linalg.norm(out.tau_nullspace) > 0.1
