"""MPVI's protected geometry: the hand and finger capsules as moved Eq. 25 spheres (beyond Paper VI).

Checks: the closest axis points and moved centres against an independent frame-placement
computation; the law's ``h`` is the true surface distance of the capsules minus the clearance;
an obstacle beside the palm, out of the EE point's reach, leaves the EE barrier inactive and
makes the hand's rows act against the motion toward it; ``tcp`` keeps the paper's single sphere;
switching the geometry rebuilds the QP with three row blocks per obstacle.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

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
from pandahrc.mpvi.controller import orientation_of
from pandahrc.mpvi.protection import ProtectedPoints, protected_points
from pandahrc.safety.capsules import link_capsules
from pandahrc.safety.protected import ProtectedGeometry, hand_geometry

RHO0 = np.array([0.358, -0.2, 0.395])


@pytest.fixture(scope="module")
def model():
    return RobotModel()


def _world_segments(model: RobotModel, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """``(a, b, r)`` of every hand and finger capsule in the world, from pinocchio frame placements."""
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, q)
    out = []
    for p in hand_geometry(model.description.urdf).primitives:
        oMf = data.oMf[model.model.getFrameId(p.link)]
        out.append((oMf.act(np.asarray(p.a)), oMf.act(np.asarray(p.b)), float(p.radius)))
    return out


def _closest_on_segment(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    ab = b - a
    s = float(np.clip((c - a) @ ab / (ab @ ab), 0.0, 1.0)) if ab @ ab > 0 else 0.0
    return a + s * ab


def _palm_obstacle(model: RobotModel, q: np.ndarray, gap: float) -> tuple[Sphere, np.ndarray]:
    """A point ``gap`` beyond the surface of the palm capsule's +y end; the hand's y axis (world)."""
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, q)
    hand = hand_geometry(model.description.urdf).primitives[0]
    assert hand.link == "panda_hand"
    oMf = data.oMf[model.model.getFrameId("panda_hand")]
    end = hand.a if hand.a[1] > 0 else hand.b
    y = oMf.rotation[:, 1]
    return Sphere("beside_palm", oMf.act(np.asarray(end)) + (hand.radius + gap) * y, 0.0), y


@pytest.mark.parametrize("compiled", [True, False])
def test_moved_centres_are_the_obstacles_minus_each_capsules_offset_from_the_ee(model, compiled):
    rng = np.random.default_rng(3)
    q = ee_start_configuration(model, RHO0) + rng.normal(0.0, 0.05, 7)
    obstacles = (Sphere("a", [0.45, -0.1, 0.3], 0.02), Sphere("b", [0.3, -0.25, 0.25], 0.0))
    points = ProtectedPoints(hand_geometry(model.description.urdf, clearance=0.01), model, compiled)
    radii = points.radii(obstacles)
    rho, rotation = model.ee_pose(q)
    centers = points.centers(rho, rotation, np.zeros((6, 3)))
    segments = _world_segments(model, q)
    assert points.count == len(segments) == 3
    for o, obs in enumerate(obstacles):
        for i, (a, b, r) in enumerate(segments):
            c = _closest_on_segment(a, b, obs.center)
            np.testing.assert_allclose(points.points[3 * o + i], c, atol=1e-12)
            np.testing.assert_allclose(centers[3 * o + i], obs.center - (c - rho), atol=1e-12)
            assert radii[3 * o + i] == pytest.approx(r + obs.radius + 0.01, abs=1e-15)
            # Eq. 25 on rho with the moved centre is the capsule's surface distance minus the clearance
            h = np.linalg.norm(rho - centers[3 * o + i]) - radii[3 * o + i]
            assert h == pytest.approx(np.linalg.norm(c - obs.center) - r - obs.radius - 0.01, abs=1e-12)


def test_the_moved_centres_velocity_is_their_finite_difference_under_the_ee_rotation(model):
    """centre_velocities = d/dt (rho_o - (c_oi - rho)) at a fixed closest point: -omega x d_oi."""
    rng = np.random.default_rng(5)
    q = ee_start_configuration(model, RHO0)
    obstacles = (Sphere("a", [0.45, -0.1, 0.3], 0.02),)
    points = ProtectedPoints(hand_geometry(model.description.urdf), model)
    points.radii(obstacles)
    rho, rotation = model.ee_pose(q)
    centers = points.centers(rho, rotation, np.zeros((3, 3))).copy()
    omega = rng.normal(size=3)
    c_dot = points.center_velocities(rho, omega, np.zeros((3, 3)))
    dt = 1e-7
    turned = pin.exp3(omega * dt) @ rotation  # the EE turned about its origin for dt
    d_ee = (points.points - rho) @ rotation  # rows R^T d: the closest points held in the EE frame
    moved = obstacles[0].center - d_ee @ turned.T
    np.testing.assert_allclose((moved - centers) / dt, c_dot, atol=1e-6)


def test_tcp_is_the_papers_single_sphere_and_hand_three_per_obstacle(model):
    assert protected_points("tcp", 0.0, model) is None
    with pytest.raises(ValueError, match="not rigid with the EE frame"):
        ProtectedPoints(
            ProtectedGeometry(tuple(link_capsules(model.description.urdf, ["panda_link5"]))), model
        )
    with pytest.raises(ValueError, match="tcp or hand"):
        protected_points("arm", 0.0, model)
    obstacle = Sphere("o", [0.4, 0.0, 0.45], 0.01)
    tcp = MpviController(MpviParameters(obstacles=(obstacle,)), model)
    assert tcp._problem.n_obstacles == 1 and tcp._radii.tolist() == [0.01 + 0.05]
    hand = MpviController(
        MpviParameters(obstacles=(obstacle,), protected_geometry="hand", protection_clearance=0.02), model
    )
    assert hand._problem.n_obstacles == 3
    np.testing.assert_allclose(hand._radii, [0.05 + 0.03, 0.015 + 0.03, 0.015 + 0.03], atol=1e-12)
    # switching rebuilds the QP (three row blocks per obstacle) and back
    tcp.reconfigure(tcp.params.with_changes(protected_geometry="hand"))
    assert tcp._problem.n_obstacles == 3 and tcp._protection is not None
    tcp.reconfigure(tcp.params.with_changes(protected_geometry="tcp"))
    assert tcp._problem.n_obstacles == 1 and tcp._protection is None and tcp._radii.tolist() == [0.01 + 0.05]
    reasons = MpviParameters(protected_geometry="arm", protection_clearance=-0.1).validate()
    assert any("protected_geometry must be one of ['tcp', 'hand']" in r for r in reasons)
    assert any("protection_clearance must be in [0, 1] m" in r for r in reasons)


@pytest.mark.parametrize("law_type", [MpviController, OneStepController])
def test_an_obstacle_beside_the_palm_acts_on_the_hand_rows_and_not_on_the_ee_row(model, law_type):
    # the hand moves at 0.3 m/s along its y axis toward a point 15 mm beyond the palm capsule's end,
    # 0.16 m from the EE point; the reference pulls 0.1 m further that way
    q = ee_start_configuration(model, RHO0)
    obstacle, y = _palm_obstacle(model, q, 0.015)
    dq = np.linalg.pinv(model.jacobian(q)) @ np.r_[0.3 * y, 0.0, 0.0, 0.0]
    dyn = model.compute(q, dq)
    assert np.linalg.norm(dyn.position - obstacle.center) > 0.15
    ref = PathReference.fixed(dyn.position + 0.1 * y)
    qd = orientation_of(dyn)
    outs = {}
    for geometry in ("tcp", "hand"):
        law = law_type(MpviParameters(obstacles=(obstacle,), protected_geometry=geometry), model)
        law.reset(MpviInputs(q, dq, dyn, 0.0, ref, qd, np.zeros(3)))
        outs[geometry] = law.compute(MpviInputs(q, dq, dyn, 0.0, ref, qd, np.zeros(3)))
    tcp, hand = outs["tcp"], outs["hand"]
    # EE row: far and inactive, the command is the reference impedance force
    assert tcp.h > 0.1 and not tcp.correction.any()
    if law_type is MpviController:
        assert tcp.status == QpStatus.UNCONSTRAINED and hand.status == QpStatus.SOLVED
    # hand rows: h is the palm capsule's surface distance (15 mm, clearance 0); the correction
    # brakes the motion toward the obstacle
    assert hand.h == pytest.approx(0.015, abs=1e-9)
    assert float(hand.correction @ y) < -1.0
    np.testing.assert_allclose(hand.force_reference, tcp.force_reference, atol=1e-12)
