"""Paper IV filter: bit-identical pass-through when inactive; h >= 0 in a closed loop toward an obstacle."""

from __future__ import annotations

import numpy as np

from pandahrc.control.cartesian_impedance import CartesianImpedance, ImpedanceGains, ImpedanceInputs
from pandahrc.control.orientation import quat_from_matrix
from pandahrc.geometry import Capsule, Sphere
from pandahrc.model.dynamics import RobotModel
from pandahrc.model.limits import Q_READY
from pandahrc.plant.simulated_panda import PlantConfig, SimulatedPanda
from pandahrc.safety.barrier import barrier_value
from pandahrc.safety.cartesian_filter import CartesianFilterInputs, CartesianSafetyFilter
from pandahrc.safety.obstacle_tracking import MovingObstacle
from pandahrc.safety.parameters import CartesianFilterParameters

MODEL = RobotModel()


def _q6() -> np.ndarray:
    q = Q_READY.copy()
    q[6] = -np.pi / 2
    return q


def test_pass_through_is_bit_identical_when_no_row_is_violated():
    q = _q6()
    dq = np.array([0.05, -0.1, 0.02, 0.1, -0.05, 0.08, 0.0])
    dyn = MODEL.compute(q, dq, drift=True)
    tau_nom = np.array([0.123456789, -1.5, 2.25, 0.3, -0.01, 0.2, 0.7])
    flt = CartesianSafetyFilter()
    far = (
        MovingObstacle(Sphere("far", dyn.position + [0.0, 0.0, -0.6], 0.05)),
        MovingObstacle(Capsule("arm", [1.0, 1.0, 0.0], [1.0, 1.0, 1.0], 0.1)),
    )
    out = flt.compute(CartesianFilterInputs(q, dq, dyn, tau_nom, np.zeros(7), far))
    assert not out.active and out.qp_status == "inactive" and not out.fallback
    assert out.tau.tobytes() == tau_nom.tobytes()
    assert np.all(out.correction == 0.0)
    np.testing.assert_array_equal(out.stiffness, flt.params.stiffness)  # K' = K, D' = D
    np.testing.assert_array_equal(out.damping, flt.params.damping_vector())
    assert out.h.shape == (2,) and np.all(out.h > 0)
    # no obstacles at all: also the nominal
    out = flt.compute(CartesianFilterInputs(q, dq, dyn, tau_nom, np.zeros(7), ()))
    assert out.tau.tobytes() == tau_nom.tobytes() and out.h_min == float("inf")


def _closed_loop(filter_on: bool, steps: int = 1500) -> tuple[np.ndarray, CartesianSafetyFilter]:
    plant = SimulatedPanda(
        PlantConfig.from_mapping(
            {"q0": _q6().tolist(), "seed": 3}, scene={"floor": True, "hold_joints": {7: -1.5708}}
        )
    )
    s = plant.state
    dyn = MODEL.compute(s.q, s.dq, drift=True)
    K = np.array([250.0, 250.0, 250.0, 10.0, 10.0, 10.0])
    nominal = CartesianImpedance(ImpedanceGains(stiffness=K, nullspace_stiffness=0.0, nullspace_damping=0.0))
    p0, quat0 = dyn.position.copy(), quat_from_matrix(dyn.rotation)
    nominal.reset(ImpedanceInputs(s.q, s.dq, dyn, p0, quat0))
    centre = p0 + np.array([0.0, 0.0, -0.12])
    obstacle = MovingObstacle(Sphere("egg", centre, 0.0))
    target = p0 + np.array([0.0, 0.0, -0.25])  # the nominal drives the TCP straight through the obstacle
    flt = CartesianSafetyFilter(CartesianFilterParameters())
    hs = []
    for _ in range(steps):
        out = nominal.compute(ImpedanceInputs(s.q, s.dq, dyn, target, quat0))
        tau = out.tau
        if filter_on:
            tau = flt.compute(
                CartesianFilterInputs(
                    s.q, s.dq, dyn, out.tau, s.tau_ext_hat_filtered, (obstacle,), -out.error
                )
            ).tau
        plant.submit("torque", tau)
        s = plant.step()
        dyn = MODEL.compute(s.q, s.dq, drift=True)
        v = dyn.J[:3, :6] @ s.dq[:6]
        hs.append(barrier_value(dyn.position - centre, v, 0.05, 10.0))
    return np.array(hs), flt


def test_closed_loop_toward_an_obstacle_keeps_h_nonnegative():
    h_off, _ = _closed_loop(False)
    assert h_off.min() < -0.5  # the nominal alone enters the protective sphere
    h_on, flt = _closed_loop(True)
    assert h_on.min() >= 0.0, h_on.min()
    assert flt.fallback_count == 0
    assert flt.tank.energy >= flt.params.tank.floor
    assert flt.qp.solves > 100  # the constraint was really active
