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


def test_assembly_camera_keeps_the_peg_out_of_the_camera_sphere_while_correcting(assembly_short):
    m = assembly_short["direct"]["metrics"]
    assert m["min_h"] >= 0.0 and m["fallbacks"] == 0 and m["robot_errors"] == []
    # the EE point's true distance to the (virtual, radius 0) camera is D_s + h, from the plant's states
    camera = m["obstacles"]["camera"]
    assert m["protected_geometry"] == "tcp" and camera["contact_time"] is None  # not a scene object
    assert camera["protected_distance"] == camera["tcp_distance"] == m["min_tcp_distance"]
    assert camera["tcp_distance"] >= 0.2 and camera["hand_distance"] == m["min_hand_distance"]
    assert m["first_correction"] is not None and m["first_correction"]["time"] < 1.2
    assert m["time_modified"] > 0.1  # the barrier acted for more than 0.1 s
    assert m["peak_operator_force"] > 5.0  # the operator pushed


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
    # the ramp over 6 s (the sphere's top reached at ~2.9 s), Eq. 79's half sine from 1.2 to 2.7 s
    runs = _both("mpvi_guidance", ["duration=6.0", "settle=1.0", "force.start=1.2", "force.end=2.7"])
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


def _guidance_on_a_real_sphere(geometry: str) -> dict[str, Any]:
    """mpvi_guidance shortened as above with the obstacle a 2 cm MuJoCo sphere (the barrier's
    radius too, D_s = 3 cm from its surface for the EE point; 5 mm clearance for the hand)."""
    return run_scenario(
        "mpvi_guidance",
        progress=False,
        via="direct",
        overrides=[
            "duration=6.0",
            "settle=1.0",
            "force.start=1.2",
            "force.end=2.7",
            "scene.objects=[{name: obstacle, type: sphere, size: [0.02], pos: [0.357, -0.2, 0.2], "
            "collide: true}]",
            "obstacles.0.radius=0.02",
            "params.safety_distance=0.03",
            f"params.protected_geometry={geometry}",
            "params.protection_clearance=0.005",
        ],
    )["metrics"]


@pytest.mark.slow
@pytest.mark.timeout(1200)
def test_guidance_on_a_real_sphere_the_hand_touches_it_with_the_ee_barrier_and_not_with_the_hand_barrier():
    tcp, hand = _guidance_on_a_real_sphere("tcp"), _guidance_on_a_real_sphere("hand")
    # EE barrier: the EE point keeps D_s, the palm comes down on the sphere
    assert tcp["protected_geometry"] == "tcp" and tcp["min_h"] >= 0.0
    assert tcp["min_tcp_distance"] >= 0.03 and tcp["min_hand_distance"] < 0.0 and tcp["contact_time"] > 1.0
    # hand barrier: every capsule keeps its clearance (within 1 mm), no contact
    assert hand["protected_geometry"] == "hand" and hand["min_h"] >= 0.0
    assert hand["min_protected_distance"] == hand["min_hand_distance"] > 0.004
    assert hand["contact_time"] == 0.0 and hand["obstacles"]["obstacle"]["contact_time"] == 0.0


def test_assembly_camera_with_the_hand_geometry_gives_the_same_digest_and_metrics_both_ways():
    runs = _both("mpvi_assembly_camera", ["duration=1.2", "params.protected_geometry=hand"])
    _assert_same(runs)
    m = runs["direct"]["metrics"]
    assert m["protected_geometry"] == "hand" and m["min_h"] >= 0.0
    assert m["min_protected_distance"] == m["min_hand_distance"] == m["obstacles"]["camera"]["hand_distance"]
