"""MPVI's protected geometry: the link 7, hand and finger capsules as moved Eq. 25 spheres (beyond
Paper VI).

Checks: link 7's capsules are the simulator's collision geometry; the closest axis points and moved
centres against an independent frame-placement computation; the law's ``h`` is the true surface
distance of the capsules minus the clearance; an obstacle beside the palm, out of the EE point's
reach, leaves the EE barrier inactive and makes the hand's rows act against the motion toward it,
one beside link 7 above the hand the link's rows; ``tcp`` keeps the paper's single sphere;
switching the geometry rebuilds the QP with five row blocks per obstacle.
"""

from __future__ import annotations

import mujoco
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
from pandahrc.mpvi.protection import MPVI_HAND_LINKS, ProtectedPoints, mpvi_hand_geometry, protected_points
from pandahrc.plant.simulated_panda import PlantConfig, SimulatedPanda
from pandahrc.safety.capsules import RobotCapsules, link_capsules
from pandahrc.safety.obstacle_tracking import MovingObstacle
from pandahrc.safety.protected import HAND_LINKS, ProtectedGeometry, hand_geometry

RHO0 = np.array([0.358, -0.2, 0.395])


@pytest.fixture(scope="module")
def model():
    return RobotModel()


def _world_segments(model: RobotModel, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """``(a, b, r)`` of every protected capsule in the world, from pinocchio frame placements."""
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, q)
    out = []
    for p in mpvi_hand_geometry(model).primitives:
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
    points = ProtectedPoints(mpvi_hand_geometry(model, clearance=0.01), model, compiled)
    radii = points.radii(obstacles)
    rho, rotation = model.ee_pose(q)
    centers = points.centers(rho, rotation, np.zeros((10, 3)))
    segments = _world_segments(model, q)
    assert points.count == len(segments) == 5  # link 7 (its body and flange lug), palm, two fingers
    for o, obs in enumerate(obstacles):
        for i, (a, b, r) in enumerate(segments):
            c = _closest_on_segment(a, b, obs.center)
            np.testing.assert_allclose(points.points[5 * o + i], c, atol=1e-12)
            np.testing.assert_allclose(centers[5 * o + i], obs.center - (c - rho), atol=1e-12)
            assert radii[5 * o + i] == pytest.approx(r + obs.radius + 0.01, abs=1e-15)
            # Eq. 25 on rho with the moved centre is the capsule's surface distance minus the clearance
            h = np.linalg.norm(rho - centers[5 * o + i]) - radii[5 * o + i]
            assert h == pytest.approx(np.linalg.norm(c - obs.center) - r - obs.radius - 0.01, abs=1e-12)


def test_the_moved_centres_velocity_is_their_finite_difference_under_the_ee_rotation(model):
    """centre_velocities = d/dt (rho_o - (c_oi - rho)) at a fixed closest point: -omega x d_oi."""
    rng = np.random.default_rng(5)
    q = ee_start_configuration(model, RHO0)
    obstacles = (Sphere("a", [0.45, -0.1, 0.3], 0.02),)
    points = ProtectedPoints(mpvi_hand_geometry(model), model)
    points.radii(obstacles)
    rho, rotation = model.ee_pose(q)
    centers = points.centers(rho, rotation, np.zeros((5, 3))).copy()
    omega = rng.normal(size=3)
    c_dot = points.center_velocities(rho, omega, np.zeros((5, 3)))
    dt = 1e-7
    turned = pin.exp3(omega * dt) @ rotation  # the EE turned about its origin for dt
    d_ee = (points.points - rho) @ rotation  # rows R^T d: the closest points held in the EE frame
    moved = obstacles[0].center - d_ee @ turned.T
    np.testing.assert_allclose((moved - centers) / dt, c_dot, atol=1e-6)


def test_tcp_is_the_papers_single_sphere_and_hand_five_per_obstacle(model):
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
    assert hand._problem.n_obstacles == 5
    # link 7's body and flange lug, the palm, two fingers: r_i + r_o + clearance
    np.testing.assert_allclose(
        hand._radii, [0.07 + 0.03, 0.045 + 0.03, 0.05 + 0.03, 0.015 + 0.03, 0.015 + 0.03], atol=1e-12
    )
    # switching rebuilds the QP (five row blocks per obstacle) and back
    tcp.reconfigure(tcp.params.with_changes(protected_geometry="hand"))
    assert tcp._problem.n_obstacles == 5 and tcp._protection is not None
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


def test_link7s_capsules_are_the_simulators_collision_geometry(model):
    """MPVI's ``hand`` adds link 7 (rigid with the EE) to the hand and fingers; its two capsules,
    the link's body and its flange lug, are the MuJoCo cylinders (and their end spheres) of
    ``panda_link7``."""
    assert MPVI_HAND_LINKS[1:] == HAND_LINKS and MPVI_HAND_LINKS[0] == "panda_link7"
    q = ee_start_configuration(model, RHO0)
    plant = SimulatedPanda(PlantConfig.from_mapping({"q0": q.tolist(), "seed": 0}, scene={"floor": True}))
    m, d = plant.mj_model, plant.mj_data
    geometry = [p for p in mpvi_hand_geometry(model).primitives if p.link == "panda_link7"]
    caps = RobotCapsules(model, geometry=geometry)
    caps.update(q, np.zeros(7))
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "panda_link7")
    geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == body]
    cylinders = [g for g in geoms if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER]
    spheres = [d.geom_xpos[g] for g in geoms if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
    segments = caps.segments()
    assert len(segments) == len(cylinders) == 2 and len(spheres) == 4
    for (link, a, b, r), cyl in zip(segments, cylinders, strict=True):
        assert link == "panda_link7"
        np.testing.assert_allclose(0.5 * (a + b), d.geom_xpos[cyl], atol=1e-9)
        axis = d.geom_xmat[cyl].reshape(3, 3)[:, 2]
        np.testing.assert_allclose(abs(float(axis @ (b - a))), 2.0 * m.geom_size[cyl][1], atol=1e-9)
        assert r == pytest.approx(m.geom_size[cyl][0], abs=1e-12)
        # the lug's cylinder is turned by 1.57 rad, not pi/2: its ends lie 5e-6 m from the spheres
        for end in (a, b):
            assert min(float(np.linalg.norm(s - end)) for s in spheres) < 1e-5


@pytest.mark.parametrize("law_type", [MpviController, OneStepController])
def test_an_obstacle_beside_link7_acts_on_its_rows(model, law_type):
    # a point 15 mm off link 7's body capsule, at its upper end (0.2 m above the palm), the EE moving
    # toward it at 0.3 m/s without turning; the hand and finger capsules do not see it
    q = ee_start_configuration(model, RHO0)
    data = model.model.createData()
    pin.framesForwardKinematics(model.model, data, q)
    oMf = data.oMf[model.model.getFrameId("panda_link7")]
    body = mpvi_hand_geometry(model).primitives[0]
    assert body.link == "panda_link7" and body.radius == pytest.approx(0.07)
    out = -oMf.rotation[:, 0]  # away from the flange lug
    obstacle = Sphere("beside_link7", oMf.act(np.asarray(body.a)) + (body.radius + 0.015) * out, 0.0)
    dq = np.linalg.pinv(model.jacobian(q)) @ np.r_[0.3 * out, 0.0, 0.0, 0.0]
    dyn = model.compute(q, dq)
    hand_only = RobotCapsules(model, geometry=hand_geometry(model.description.urdf).primitives)
    hand_only.update(q, dq)
    assert min(hand_only.nearest((MovingObstacle(obstacle),)).surface_distance) > 0.1
    ref = PathReference.fixed(dyn.position + 0.1 * out)
    qd = orientation_of(dyn)
    law = law_type(MpviParameters(obstacles=(obstacle,), protected_geometry="hand"), model)
    law.reset(MpviInputs(q, dq, dyn, 0.0, ref, qd, np.zeros(3)))
    got = law.compute(MpviInputs(q, dq, dyn, 0.0, ref, qd, np.zeros(3)))
    if law_type is MpviController:
        assert got.status == QpStatus.SOLVED
    assert got.h == pytest.approx(0.015, abs=1e-9)
    assert float(got.correction @ out) < -1.0
