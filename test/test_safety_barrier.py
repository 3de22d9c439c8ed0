"""Barrier h (Paper IV Eq. 31) and its derivative (Eq. 40; Paper V Eqs. 31-33) against finite
differences of h along rigid-body trajectories integrated with RK4 on the pinocchio model."""

from __future__ import annotations

import numpy as np
import pytest

from pandahrc.geometry import Capsule, Sphere
from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import Q_READY
from pandahrc.safety.barrier import barrier_value, braking_barrier, kappa
from pandahrc.safety.capsules import RobotCapsules
from pandahrc.safety.cartesian_filter import CartesianFilterInputs, CartesianSafetyFilter, cartesian_terms
from pandahrc.safety.obstacle_tracking import MovingObstacle
from pandahrc.safety.parameters import BarrierParameters, CartesianFilterParameters

MODEL = RobotModel()
DT = 1e-4


def _torque(t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """A smooth, bounded test torque (no gravity: the model's dynamics below is gravity-free)."""
    return np.array([3.0, -4.0, 2.0, 3.0, 0.5, 0.4, 0.2]) * np.sin(4.0 * t + np.arange(7)) - 2.0 * dq


def _accel(q: np.ndarray, dq: np.ndarray, tau: np.ndarray, dof: int) -> np.ndarray:
    dyn = MODEL.compute(q, dq)
    ddq = np.zeros(7)
    ddq[:dof] = np.linalg.solve(dyn.M[:dof, :dof], (tau - dyn.coriolis)[:dof])
    return ddq


def _rk4(q, dq, t, dof, torque):
    def f(q_, dq_, t_):
        return dq_, _accel(q_, dq_, torque(t_, q_, dq_), dof)

    k1 = f(q, dq, t)
    k2 = f(q + 0.5 * DT * k1[0], dq + 0.5 * DT * k1[1], t + 0.5 * DT)
    k3 = f(q + 0.5 * DT * k2[0], dq + 0.5 * DT * k2[1], t + 0.5 * DT)
    k4 = f(q + DT * k3[0], dq + DT * k3[1], t + DT)
    q_n = q + DT / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
    dq_n = dq + DT / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return q_n, dq_n


def _trajectory(dof: int, steps: int, torque, seed: int = 0):
    rng = np.random.default_rng(seed)
    q = Q_READY.copy()
    if dof == 6:
        q[6] = -np.pi / 2
    dq = np.zeros(7)
    dq[:dof] = rng.normal(0.0, 0.4, dof)
    out = [(0.0, q.copy(), dq.copy())]
    for k in range(steps):
        q, dq = _rk4(q, dq, k * DT, dof, torque)
        out.append(((k + 1) * DT, q.copy(), dq.copy()))
    return out


def test_kappa_is_odd_power_and_sign_preserving():
    p = BarrierParameters(gamma=2.0, exponent=3)
    assert kappa(0.5, p) == pytest.approx(2.0 * 0.125)
    assert kappa(-0.5, p) == pytest.approx(-2.0 * 0.125)


def test_barrier_value_matches_eq31_by_hand():
    drho = np.array([0.3, 0.0, 0.4])  # |drho| = 0.5
    v = np.array([-0.1, 0.0, 0.0])
    h = barrier_value(drho, v, 0.05, 10.0)
    assert h == pytest.approx(np.sqrt(2 * 10.0 * 0.45) + (-0.03) / 0.5, rel=1e-12)
    # continued outside the protective sphere: negative, continuous at d = D_s
    assert barrier_value(drho, np.zeros(3), 0.6, 10.0) == pytest.approx(-np.sqrt(2 * 10.0 * 0.1))


@pytest.mark.parametrize("dof", [6, 7])
@pytest.mark.parametrize("with_correction", [False, True])
def test_cartesian_barrier_derivative_matches_finite_differences(dof: int, with_correction: bool):
    """Eq. 40 with Gamma, Phi from the rigid-body model equals d h / dt along the trajectory."""
    flt = CartesianSafetyFilter(CartesianFilterParameters(dof=dof))
    du = np.array([4.0, -3.0, 5.0, 0.0, 0.0, 0.0]) if with_correction else np.zeros(6)

    def torque(t, q, dq):
        tau = _torque(t, q, dq)
        if with_correction:
            J = MODEL.compute(q, dq).J
            tau = tau.copy()
            tau[:dof] += J[:, :dof].T @ du
        return tau

    traj = _trajectory(dof, 1200, torque, seed=dof)
    obstacle = MovingObstacle(Sphere("egg", [0.45, 0.1, 0.35], 0.0), np.array([0.05, -0.02, 0.0]))
    hs = []
    predicted = []
    for t, q, dq in traj:
        dyn = MODEL.compute(q, dq, drift=True)
        c_t = obstacle.shape.center + obstacle.velocity * t  # the obstacle moves at constant velocity
        moved = MovingObstacle(Sphere("egg", c_t, 0.0), obstacle.velocity)
        v = (dyn.J[:, :dof] @ dq[:dof])[:3]
        hs.append(barrier_value(dyn.position - c_t, v - obstacle.velocity, 0.05, 10.0))
        tau_nom = _torque(t, q, dq)
        rows, _, _ = flt.barriers(CartesianFilterInputs(q, dq, dyn, tau_nom, np.zeros(7), (moved,)))
        predicted.append(rows[0].hdot_free + rows[0].gradient @ du)
        assert rows[0].h == pytest.approx(hs[-1], rel=1e-12, abs=1e-12)
    hs = np.array(hs)
    fd = (hs[2:] - hs[:-2]) / (2 * DT)
    pred = np.array(predicted[1:-1])
    scale = np.max(np.abs(fd))
    assert scale > 0.1  # the trajectory really moves relative to the obstacle
    np.testing.assert_allclose(pred, fd, atol=2e-5 * scale)


def test_paper_blocks_of_eqs_35_36_are_blocks_of_the_exact_rows():
    """Gamma (Eq. 36) is the 3x3 block of J M^-1 J^T; Phi v (Eq. 35) the block part of J M^-1 C dq - dJ dq."""
    q = Q_READY.copy()
    q[6] = -np.pi / 2
    dq = np.array([0.2, -0.3, 0.1, 0.4, -0.2, 0.3, 0.0])
    dyn = MODEL.compute(q, dq, coriolis_matrix=True, drift=True)
    import pinocchio as pin

    pin.computeJointJacobiansTimeVariation(MODEL.model, MODEL.data, q, dq)
    dJ = pin.getFrameJacobianTimeVariation(
        MODEL.model, MODEL.data, MODEL.ee_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    )
    J, M, C = dyn.J[:, :6], dyn.M[:6, :6], dyn.C[:6, :6]
    terms = cartesian_terms(M, C, J, dJ[:, :6])
    G = J @ np.linalg.solve(M, J.T)
    np.testing.assert_allclose(terms.Gamma, G[:3, :3], rtol=1e-9, atol=1e-12)
    xi_dot = J @ dq[:6]
    exact = J @ np.linalg.solve(M, C @ dq[:6]) - dJ[:, :6] @ dq[:6]
    full = np.linalg.inv(terms.M_xi) @ terms.C_xi @ xi_dot
    np.testing.assert_allclose(full, exact, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(
        terms.Phi @ xi_dot[:3],
        full[:3] - (np.linalg.inv(terms.M_xi) @ terms.C_xi)[:3, 3:] @ xi_dot[3:],
        rtol=1e-8,
        atol=1e-10,
    )


@pytest.mark.parametrize("shape", ["sphere", "capsule"])
def test_link_barrier_derivative_matches_finite_differences(shape: str):
    """Paper V Eqs. 31-33 at a material point of the elbow link: J_i, dJ_i dq and M^-1 terms."""
    capsules = RobotCapsules(MODEL)
    traj = _trajectory(7, 1000, _torque, seed=3)
    obs = (
        Sphere("head", [0.35, 0.35, 0.7], 0.1)
        if shape == "sphere"
        else Capsule("arm", [0.3, 0.4, 0.5], [0.3, 0.4, 0.9], 0.05)
    )
    mo = MovingObstacle(obs)
    # the material point: the closest point of panda_link4 at t = 0, fixed in the link frame
    t0, q0, dq0 = traj[0]
    capsules.update(q0, dq0)
    lp0 = next(p for p in capsules.closest_points(mo, dq0) if p.link == "panda_link4")
    fid = MODEL.model.getFrameId("panda_link4")
    oMf = MODEL.model.createData()
    import pinocchio as pin

    pin.framesForwardKinematics(MODEL.model, oMf, q0)
    local = oMf.oMf[fid].actInv(lp0.point)
    rho_o = lp0.obstacle_point
    D_s = 0.05 + lp0.radius + obs.radius
    params = BarrierParameters()
    hs, pred = [], []
    for t, q, dq in traj:
        pin.framesForwardKinematics(MODEL.model, oMf, q)
        p = oMf.oMf[fid].act(local)
        capsules.update(q, dq)
        J, drift = capsules.point_kinematics("panda_link4", p, dq)
        dyn = MODEL.compute(q, dq)
        tau = _torque(t, q, dq)
        ddq = np.linalg.solve(dyn.M, tau - dyn.coriolis)
        row = braking_barrier(p - rho_o, J @ dq, J @ ddq + drift, np.zeros((3, 1)), params, D_s)
        hs.append(row.h)
        pred.append(row.hdot_free)
    hs = np.array(hs)
    fd = (hs[2:] - hs[:-2]) / (2 * DT)
    scale = np.max(np.abs(fd))
    assert scale > 0.05
    np.testing.assert_allclose(np.array(pred[1:-1]), fd, atol=2e-5 * scale)
