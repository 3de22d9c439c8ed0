"""Protected robot geometry: the hand and finger capsules are the simulator's collision geometry, the
Jacobian of every protected point and the kernel's force coefficients match finite differences, the
monitor's distances, h and contact time, and every bad declaration is refused with its reason."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from pandahrc.geometry import Capsule, Sphere
from pandahrc.model.dynamics import RobotModel
from pandahrc.plant.simulated_panda import PlantConfig, SimulatedPanda
from pandahrc.safety import barrier_kernel as kern
from pandahrc.safety.barrier import barrier_value
from pandahrc.safety.capsules import CapsuleGeometry, RobotCapsules
from pandahrc.safety.obstacle_tracking import MovingObstacle
from pandahrc.safety.parameters import BarrierParameters, CartesianFilterParameters
from pandahrc.safety.protected import (
    HAND_LINKS,
    TCP_RADIUS,
    ProtectedGeometry,
    ProtectionMonitor,
    hand_geometry,
    protected_geometry,
    protected_objects,
    scene_obstacle,
    scene_tool_capsule,
    tcp_sphere,
    tool_capsule,
    with_tool,
)

MODEL = RobotModel()
Q = np.array([0.1, -0.6, 0.2, -2.2, 0.1, 1.7, -1.2])
DQ = np.array([0.3, -0.2, 0.25, 0.4, -0.3, 0.5, 0.35])
BARRIER = BarrierParameters(gamma=1.0, exponent=3, safety_distance=0.05, braking_acceleration=10.0)


def _hand() -> RobotCapsules:
    caps = RobotCapsules(MODEL, geometry=hand_geometry(MODEL.description.urdf).primitives)
    caps.update(Q, DQ)
    return caps


def _near_hand_sphere(caps: RobotCapsules) -> MovingObstacle:
    """A sphere 4 cm beside the palm capsule's midpoint (every hand primitive gets a row)."""
    _, a, b, _ = caps.segments()[0]
    return MovingObstacle(Sphere("egg", 0.5 * (a + b) + np.array([0.0, 0.0, 0.09]), 0.02))


def test_hand_geometry_is_the_simulators_collision_geometry():
    plant = SimulatedPanda(PlantConfig.from_mapping({"q0": Q.tolist(), "seed": 0}, scene={"floor": True}))
    m, d = plant.mj_model, plant.mj_data
    caps = RobotCapsules(MODEL, geometry=hand_geometry().primitives)
    caps.update(Q, np.zeros(7))
    assert [s[0] for s in caps.segments()] == list(HAND_LINKS)
    for link, a, b, r in caps.segments():
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, link)
        geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == body]
        (cyl,) = [g for g in geoms if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER]
        # the capsule axis is the MuJoCo cylinder's: centre, z axis, half length, radius
        np.testing.assert_allclose(0.5 * (a + b), d.geom_xpos[cyl], atol=1e-9)
        axis = d.geom_xmat[cyl].reshape(3, 3)[:, 2]
        np.testing.assert_allclose(abs(float(axis @ (b - a))), 2.0 * m.geom_size[cyl][1], atol=1e-9)
        assert r == pytest.approx(m.geom_size[cyl][0], abs=1e-12)
        # its end spheres: the URDF places them at the ideal ends while the palm cylinder is
        # turned by 1.57 rad, not pi/2, which moves its ends by 6e-5 m
        spheres = [d.geom_xpos[g] for g in geoms if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
        ends = sorted(spheres, key=lambda c: float(np.linalg.norm(c - a)))
        assert np.linalg.norm(ends[0] - a) < 1e-4 and np.linalg.norm(ends[1] - b) < 1e-4


def _material_point(caps: RobotCapsules, link: str, world: np.ndarray):
    """World position of the link-fixed point that is at ``world`` at ``Q``, as a function of q."""
    data = MODEL.model.createData()
    fid = MODEL.model.getFrameId(link)
    pin.framesForwardKinematics(MODEL.model, data, Q)
    local = data.oMf[fid].actInv(world)

    def at(q: np.ndarray) -> np.ndarray:
        pin.framesForwardKinematics(MODEL.model, data, q)
        return data.oMf[fid].act(local)

    return at


def test_jacobian_of_every_protected_point_matches_finite_differences():
    caps = _hand()
    obstacle = _near_hand_sphere(caps)
    points = caps.closest_points(obstacle, DQ)
    assert [p.link for p in points] == list(HAND_LINKS)
    eps = 1e-6
    for lp in points:
        at = _material_point(caps, lp.link, lp.point)
        J_fd = np.column_stack(
            [(at(Q + eps * e) - at(Q - eps * e)) / (2 * eps) for e in np.eye(7)]
        )  # dp/dq of the body point
        np.testing.assert_allclose(lp.jacobian, J_fd, atol=1e-8)
        np.testing.assert_allclose(lp.velocity, J_fd @ DQ, atol=1e-8)
        # drift dJ dq: the point's acceleration at ddq = 0, d/dt (J(q(t)) dq) along q(t) = Q + t DQ
        J_plus = np.column_stack(
            [(at(Q + eps * DQ + eps * e) - at(Q + eps * DQ - eps * e)) / (2 * eps) for e in np.eye(7)]
        )
        np.testing.assert_allclose(lp.drift, (J_plus - J_fd) @ DQ / eps, atol=2e-4)


def test_kernel_force_coefficients_are_each_points_own_jacobian():
    """``extra[i, e] = -drho_i^T J_i g_e`` (Paper IV Eq. 43 through the point's own Jacobian)."""
    caps = _hand()
    obstacle = _near_hand_sphere(caps)
    rng = np.random.default_rng(4)
    g = rng.normal(size=(7, 3))  # three input directions
    X = np.zeros((14, 6))
    X[:7, 0], X[7:, 3] = DQ, DQ
    X[:7, 1] = rng.normal(size=7)
    X[:7, 2], X[:7, 4], X[:7, 5] = g[:, 0], g[:, 1], g[:, 2]
    out = caps.barrier_rows((obstacle,), X, BARRIER, safety_distance=0.0)
    extra = caps.extra_coefficients
    assert out.shape[0] == 3 and extra.shape == (3, 2)
    for i, lp in enumerate(caps.closest_points(obstacle, DQ)):
        drho = lp.point - lp.obstacle_point
        coef = -(drho @ lp.jacobian @ g)
        assert out[i, kern.COEF] == pytest.approx(coef[0], abs=1e-12)
        np.testing.assert_allclose(extra[i], coef[1:], atol=1e-12)
        # the barrier with D_s,i = r_i + r_o (clearance 0)
        D = lp.radius + obstacle.radius
        assert out[i, kern.H] == pytest.approx(barrier_value(drho, lp.velocity, D, 10.0), abs=1e-12)
        assert out[i, kern.CLEAR] == pytest.approx(lp.surface_distance, abs=1e-12)


def test_monitor_counts_contact_and_keeps_minimum_distances():
    caps = _hand()
    obstacle = _near_hand_sphere(caps)
    hand = caps.closest_points(obstacle, np.zeros(7))
    monitor = ProtectionMonitor(hand_geometry(clearance=0.01), (obstacle.shape,), BARRIER, MODEL)
    p_tcp, _ = MODEL.ee_pose(Q)
    monitor.step(Q, np.zeros(7), p_tcp, np.zeros(3), (("panda_hand", "egg"), ("panda_link7", "table")))
    monitor.step(Q, np.zeros(7), p_tcp, np.zeros(3), ())
    monitor.step(Q, np.zeros(7), p_tcp, np.zeros(3), (("panda_leftfinger", "egg"),))
    rec = monitor.records()["egg"]
    assert rec.contact_time == pytest.approx(0.002)
    d_min = min(p.surface_distance for p in hand)
    assert rec.min_hand_distance == pytest.approx(d_min, abs=1e-12)
    assert rec.min_distance == pytest.approx(d_min, abs=1e-12)
    assert rec.min_h == pytest.approx(math.copysign(math.sqrt(20.0 * abs(d_min - 0.01)), d_min - 0.01))
    m = monitor.metrics()
    assert m["protected_geometry"] == "hand" and not m["passed"] and m["contact_time"] == rec.contact_time
    assert m["min_distance_minus_ds"] == pytest.approx(d_min - 0.01, abs=1e-12)


def test_monitor_tcp_rows_are_the_papers_metric():
    """Without geometry: ``D_s + r_o``; the TCP sphere: ``r_rb + r_o + clearance``; same numbers here."""
    centre = MODEL.ee_pose(Q)[0] + np.array([0.05, -0.03, 0.02])
    v = np.array([0.1, 0.2, -0.3])
    papers = ProtectionMonitor(None, (Sphere("egg", centre, 0.0),), BARRIER, MODEL)
    tcp = ProtectionMonitor(tcp_sphere(), (Sphere("egg", centre, 0.025),), BARRIER, MODEL)
    p_tcp = MODEL.ee_pose(Q)[0]
    for mon in (papers, tcp):
        mon.step(Q, DQ, p_tcp, v, ())
    expected = barrier_value(p_tcp - centre, v, 0.05, 10.0)
    assert papers.metrics()["min_h"] == expected and tcp.metrics()["min_h"] == expected
    assert papers.metrics()["min_distance_minus_ds"] == tcp.metrics()["min_distance_minus_ds"]
    assert tcp.metrics()["passed"] and tcp.metrics()["protected_geometry"] == "tcp"


def test_declarations_from_a_scenario():
    g = protected_geometry({"robot": "tcp", "tcp_radius": 0.03, "clearance": 0.01})
    assert g.is_tcp_sphere and g.tcp_radius == 0.03 and g.clearance == 0.01
    assert protected_geometry(None).tcp_radius == TCP_RADIUS
    hand = protected_geometry("hand")
    assert not hand.is_tcp_sphere and [p.link for p in hand.primitives] == list(HAND_LINKS)
    scene = {
        "objects": [
            {"name": "egg", "type": "sphere", "size": [0.025], "pos": [0.3, 0.1, 0.4]},
            {"name": "rod", "type": "capsule", "size": [0.01, 0.1], "pos": [0.5, 0.0, 0.3],
             "quat": [math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0]},
        ]
    }  # fmt: skip
    egg, rod = protected_objects(scene, ["egg", "rod"])
    assert isinstance(egg, Sphere) and egg.radius == 0.025
    np.testing.assert_array_equal(egg.center, [0.3, 0.1, 0.4])
    assert isinstance(rod, Capsule) and rod.radius == 0.01
    # local z turned 90 deg about x: the axis is -y, half length 0.1
    np.testing.assert_allclose(rod.a, [0.5, 0.1, 0.3], atol=1e-12)
    np.testing.assert_allclose(rod.b, [0.5, -0.1, 0.3], atol=1e-12)


@pytest.mark.parametrize(
    ("spec", "reason"),
    [
        ({"robot": "elbow"}, "protect.robot must be one of"),
        ({"robot": "hand", "margin": 0.1}, "unknown keys ['margin']"),
        ({"robot": "hand", "clearance": -0.01}, "clearance must be >= 0"),
        ({"robot": "tcp", "tcp_radius": float("nan")}, "radius must be >= 0"),
        ({"robot": "tcp", "tcp_radius": -0.1}, "radius must be >= 0"),
    ],
)
def test_bad_declarations_are_refused(spec, reason):
    with pytest.raises(ValueError) as err:
        protected_geometry(spec)
    assert reason in str(err.value)


def test_bad_objects_and_frames_are_refused():
    scene = {"objects": [{"name": "box", "type": "box", "size": [0.1, 0.1, 0.1]}]}
    with pytest.raises(ValueError, match="not scene objects"):
        protected_objects(scene, ["egg"])
    with pytest.raises(ValueError, match="needs a sphere"):
        protected_objects(scene, ["box"])
    with pytest.raises(ValueError, match="needs a sphere"):
        scene_obstacle({"name": "egg", "type": "sphere", "size": [0.02, 0.03]})
    with pytest.raises(ValueError, match=r"robot frames \['panda_thumb'\] not in the model"):
        RobotCapsules(MODEL, geometry=[CapsuleGeometry("panda_thumb", np.zeros(3), np.zeros(3), 0.01)])
    empty = ProtectedGeometry(())
    assert "at least one primitive" in " ".join(empty.validate())
    with pytest.raises(ValueError, match="at least one primitive"):
        CartesianFilterParameters(protected=empty).check()
    with pytest.raises(ValueError, match="not the TCP sphere"):
        _ = hand_geometry().tcp_radius
    egg = Sphere("egg", np.zeros(3), 0.02)
    with pytest.raises(ValueError, match="unique"):
        ProtectionMonitor(None, (egg, egg), BARRIER, MODEL)
    with pytest.raises(ValueError, match="at least one protected object"):
        ProtectionMonitor(None, (), BARRIER, MODEL)


def test_the_held_tools_capsule_is_the_simulators_peg():
    from pandahrc.experiments.learning.tasks import load_task

    scene = load_task("peg_in_hole", dof=7).scene_spec()
    plant = SimulatedPanda(PlantConfig.from_mapping({"q0": Q.tolist(), "seed": 0}, scene=scene))
    m, d = plant.mj_model, plant.mj_data
    tool = tool_capsule(scene_tool_capsule(scene["tool"]))
    caps = RobotCapsules(MODEL, geometry=(tool,))
    caps.update(Q, np.zeros(7))
    ((link, a, b, r),) = caps.segments()
    peg = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, scene["tool"]["name"])
    assert link == "panda_hand" and m.geom_type[peg] == mujoco.mjtGeom.mjGEOM_CYLINDER
    np.testing.assert_allclose(0.5 * (a + b), d.geom_xpos[peg], atol=1e-9)
    axis = d.geom_xmat[peg].reshape(3, 3)[:, 2]
    np.testing.assert_allclose(np.abs(b - a), np.abs(2.0 * m.geom_size[peg][1] * axis), atol=1e-9)
    assert r == pytest.approx(m.geom_size[peg][0], abs=1e-12)
    both = with_tool(hand_geometry(), tool)
    assert [p.link for p in both.primitives] == [*HAND_LINKS, "panda_hand"] and both.primitives[3] is tool
    assert both.name == "hand+tool"


@pytest.mark.parametrize(
    ("values", "reason"),
    [
        ([0.0] * 6, "7 finite values"),
        ([0.0] * 6 + [math.nan], "7 finite values"),
        ([0.0] * 6 + [-0.01], ">= 0"),
    ],
)
def test_bad_tool_capsules_are_refused(values, reason):
    with pytest.raises(ValueError, match=reason):
        tool_capsule(values)


def test_a_tool_of_another_shape_is_refused():
    with pytest.raises(ValueError, match="sphere, cylinder or capsule"):
        scene_tool_capsule({"name": "plate", "type": "box", "size": [0.1, 0.1, 0.01]})
    assert scene_tool_capsule({"type": "sphere", "size": [0.02], "pos": [0.0, 0.0, 0.1]}) == [
        0.0,
        0.0,
        0.1,
        0.0,
        0.0,
        0.1,
        0.02,
    ]
