"""Paper VI's experiments through the node suite: ``--via nodes`` (the real ``mpvi_controller``
and the hardware over loopback DDS, the operator in an input node) and ``--via direct`` (the
same stage and inputs on the direct closed loop) give the same joint-state digest and metrics,
and the paper's claims hold on the shortened scenarios (h >= 0; MPVI passes the obstacle under
the guidance force where the 1-step compliance baseline stays stuck; MPVI's MAE to the
reference impedance path below the baseline's)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from pandahrc.scenarios.runner import run_scenario

#: mpvi_guidance shortened: the ramp over 6 s (the sphere's top reached at ~2.9 s), Eq. 79's half
#: sine from 1.2 to 2.7 s
GUIDANCE_SHORT = ["duration=6.0", "settle=1.0", "force.start=1.2", "force.end=2.7"]
WALL_CLOCK = ("step_time", "solve_time", "cpu_time", "law_time", "dynamics_time")


def _untimed(value: Any) -> Any:
    """The metrics without their wall-clock figures (the only ones two runs of a seed differ in)."""
    if isinstance(value, dict):
        return {k: _untimed(v) for k, v in value.items() if not any(w in k for w in WALL_CLOCK)}
    return value


def _both(name: str, overrides: list[str]) -> dict[str, dict[str, Any]]:
    return {
        via: run_scenario(name, progress=False, overrides=overrides, via=via) for via in ("direct", "nodes")
    }


def _assert_same(runs: dict[str, dict[str, Any]]) -> None:
    direct, nodes = runs["direct"], runs["nodes"]
    assert direct["via"] == "direct" and nodes["via"] == "nodes"
    assert direct["digest"] and len(direct["digest"]) == 64
    assert nodes["digest"] == direct["digest"]
    assert _untimed(nodes["metrics"]) == _untimed(direct["metrics"])
    assert direct["sim_duration"] == nodes["sim_duration"]


def test_the_stage_takes_the_node_values_of_the_scenario_parameters():
    from pandahrc.geometry import Sphere
    from pandahrc.mpvi.parameters import MpviParameters
    from pandahrc.stages.mpvi_controller import parameters_from_values, values_from_parameters

    p = MpviParameters(
        obstacles=(Sphere("camera", np.array([0.38, 0.0, 0.33]), 0.01),),
        gamma=2.5,
        horizon=7,
        max_correction=40.0,
    )
    back = parameters_from_values(values_from_parameters(p, "one_step"))
    assert back.gamma == 2.5 and back.horizon == 7 and back.max_correction == 40.0
    np.testing.assert_array_equal(back.obstacles[0].center, [0.38, 0.0, 0.33])
    assert back.obstacles[0].radius == 0.01
    assert parameters_from_values(values_from_parameters(MpviParameters())) == MpviParameters()
    hand = MpviParameters(protected_geometry="hand", protection_clearance=0.01)
    assert parameters_from_values(values_from_parameters(hand)) == hand
    with pytest.raises(ValueError, match="solver_eps"):
        values_from_parameters(MpviParameters(solver_eps=1e-3))
    on_daqp = values_from_parameters(MpviParameters(solver="daqp"))
    assert on_daqp["solver"] == "daqp" and parameters_from_values(on_daqp).solver == "daqp"
    assert MpviParameters(solver="osqp").validate() == [
        "solver must be one of ['proxsuite', 'daqp'], got 'osqp'"
    ]


@pytest.fixture(scope="module")
def assembly_short():
    """mpvi_assembly_camera shortened to 1.2 s (the task ramp too): the operator grips at 0.5 s
    while MPVI holds the peg off the camera's 0.2 m sphere."""
    return _both("mpvi_assembly_camera", ["duration=1.2"])


def test_assembly_camera_gives_the_same_digest_and_metrics_both_ways(assembly_short):
    _assert_same(assembly_short)


def test_assembly_camera_keeps_the_hand_out_of_the_camera_sphere_while_correcting(assembly_short):
    m = assembly_short["direct"]["metrics"]
    assert m["min_h"] >= 0.0 and m["fallbacks"] == 0 and m["robot_errors"] == []
    assert m["safety_passed"] is True and m["h_nonnegative"] is True
    # the camera is a scene object (r 5 cm) and the hand and finger capsules keep the declared
    # 12.5 cm clearance to its surface (h >= 0), the true distances from the plant's states
    camera = m["obstacles"]["camera"]
    assert m["protected_geometry"] == "hand" and camera["contact_time"] == 0.0 == m["contact_time"]
    assert camera["protected_distance"] == camera["hand_distance"] == m["min_hand_distance"]
    assert camera["hand_distance"] >= 0.125 and camera["tcp_distance"] > camera["hand_distance"]
    assert m["first_correction"] is not None and m["first_correction"]["time"] < 1.2
    assert m["time_modified"] > 0.1  # the barrier acted for more than 0.1 s
    assert m["peak_operator_force"] > 5.0  # the operator pushed


def _papers_form(name: str, tmp_path: Any) -> str:
    """Scenario ``name`` in Paper VI's form: a virtual point obstacle (radius 0, no scene object)
    and ``params.safety_distance`` = the ``R`` the shipped ``protect`` block gives the EE point."""
    import yaml

    from pandahrc.scenarios.loader import load_scenario

    spec = load_scenario(name)
    protect = spec.pop("protect")
    scene_objects = {o["name"]: o for o in spec["scene"].pop("objects")}
    spec["obstacles"] = [
        {"name": n, "center": scene_objects[n]["pos"], "radius": 0.0} for n in protect["objects"]
    ]
    radius = scene_objects[protect["objects"][0]]["size"][0]
    spec["params"]["safety_distance"] = radius + (protect["tcp_radius"] + protect["clearance"])
    path = tmp_path / f"{name}_papers.yaml"
    path.write_text(yaml.safe_dump(spec))
    return str(path)


def test_the_ee_point_protection_of_a_scene_object_reproduces_paper_vi_s_virtual_obstacle(tmp_path):
    """protect.robot tcp on the camera as a colliding scene object gives the joint-state stream
    of Paper VI's virtual obstacle (same R = r_o + r_rb + clearance = 0.2 m, bit for bit: the EE
    point's barrier is unchanged and the untouched object changes no physics)."""
    short = ["duration=1.2"]
    papers = run_scenario(
        _papers_form("mpvi_assembly_camera", tmp_path), progress=False, overrides=short, via="direct"
    )
    tcp = run_scenario(
        "mpvi_assembly_camera", progress=False, overrides=[*short, "protect.robot=tcp"], via="direct"
    )
    assert tcp["digest"] == papers["digest"]
    assert tcp["metrics"]["min_h"] == papers["metrics"]["min_h"]
    assert papers["metrics"]["contact_time"] is None  # a virtual obstacle is never touched
    assert tcp["metrics"]["contact_time"] == 0.0 and tcp["metrics"]["protected_geometry"] == "tcp"


def test_a_protect_block_declares_the_geometry_once():
    from pandahrc.scenarios.loader import ScenarioError

    with pytest.raises(ScenarioError, match="declared by protect"):
        run_scenario("mpvi_guidance", progress=False, overrides=["params.safety_distance=0.05"], via="direct")
    with pytest.raises(ScenarioError, match="not scene objects"):
        run_scenario("mpvi_guidance", progress=False, overrides=["protect.objects=[egg]"], via="direct")
    with pytest.raises(ScenarioError, match="written for spheres"):
        run_scenario(
            "mpvi_guidance",
            progress=False,
            overrides=["scene.objects.0.type=capsule", "scene.objects.0.size=[0.02, 0.05]"],
            via="direct",
        )


def test_assembly_camera_on_daqp_gives_the_same_digest_both_ways_and_keeps_the_peg_out(assembly_short):
    """``params.solver: daqp`` (the scenario's MpviParameters -> the node's ``solver``): direct and
    nodes agree; the claims hold. The digest is not proxsuite's: proxsuite's solutions lie up to its
    tolerance off the exact ones, which moves a value across the 1e-4 N rounding grid now and then."""
    runs = _both("mpvi_assembly_camera", ["duration=1.2", "params.solver=daqp"])
    _assert_same(runs)
    m = runs["direct"]["metrics"]
    assert m["min_h"] >= 0.0 and m["fallbacks"] == 0 and m["robot_errors"] == []
    assert m["time_modified"] > 0.1 and m["peak_operator_force"] > 5.0
    assert runs["direct"]["digest"] != assembly_short["direct"]["digest"]


@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_guidance_short_same_both_ways_and_mpvi_passes_where_the_baseline_sticks():
    # Paper VI's form: the EE point and a virtual obstacle (the ball is seen, not touched)
    runs = _both("mpvi_guidance", [*GUIDANCE_SHORT, "protect.robot=tcp", "scene.objects.0.collide=false"])
    _assert_same(runs)
    m = runs["nodes"]["metrics"]
    assert m["mpvi_passed"] is True and m["baseline_passed"] is False
    assert m["min_h_mpvi"] >= 0.0 > m["min_h_baseline"]
    assert m["final_distance_mpvi"] < 0.02 < m["final_distance_baseline"]


@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_free_motion_short_reduces_the_mae_to_the_reference_impedance_path():
    runs = _both("mpvi_free_motion", ["gammas=[5.0]", "duration=6.0"])
    _assert_same(runs)
    m = runs["direct"]["metrics"]
    assert m["min_h_mpvi"] >= 0.0 > m["min_h_baseline"]
    assert m["mae_mpvi"] < m["mae_baseline"] and m["mae_reduction"] > 0.5
    # the hand and fingers keep off the ball; the 1-step baseline's hand rows let them touch it
    assert m["protected_geometry"] == "hand" and m["safety_passed"] is True and m["contact_time"] == 0.0
    assert m["baseline_contact_time"] > 0.0 and m["baseline_safety_passed"] is False


def _guidance_on_the_ball(robot: str) -> dict[str, Any]:
    """mpvi_guidance shortened, its obstacle the shipped ball (2.5 cm radius) protected by the
    EE point (``tcp``: R = 5 cm, Paper VI's D_s) or by the hand and finger capsules."""
    overrides = [*GUIDANCE_SHORT, f"protect.robot={robot}"]
    return run_scenario("mpvi_guidance", progress=False, via="direct", overrides=overrides)["metrics"]


@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_guidance_on_the_ball_the_hand_touches_it_with_the_ee_barrier_and_not_with_the_hand_barrier():
    tcp, hand = _guidance_on_the_ball("tcp"), _guidance_on_the_ball("hand")
    # EE barrier: the EE point keeps its 2.5 cm off the ball, the palm comes down on it
    assert tcp["protected_geometry"] == "tcp" and tcp["h_nonnegative"] is True
    assert tcp["min_tcp_distance"] >= 0.025 and tcp["min_hand_distance"] < 0.0 and tcp["contact_time"] > 1.0
    assert tcp["safety_passed"] is False
    # hand barrier: every capsule stays outside the ball, no contact; the 1-step baseline touches it
    assert hand["protected_geometry"] == "hand" and hand["min_h"] >= 0.0
    assert hand["min_protected_distance"] == hand["min_hand_distance"] >= 0.0
    assert hand["contact_time"] == 0.0 and hand["obstacles"]["obstacle"]["contact_time"] == 0.0
    assert hand["safety_passed"] is True
    assert hand["baseline_contact_time"] > 0.0 and hand["baseline_safety_passed"] is False
