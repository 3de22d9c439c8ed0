"""The Paper VI scenarios through the runner on the direct closed loop (the nodes give the same
answer: test_experiments_mpvi.py): the double integrator, free motion at gamma = 5 (full 10 s:
the baseline's behaviour near the sphere needs it), the Eq. 79 guidance (full; Paper VI's virtual
obstacle and the shipped ball with the hand protected), and the assembly with the camera
shortened to 3 s (keys only)."""

from __future__ import annotations

import pytest

from pandahrc.scenarios.runner import run_scenario

TIMING_KEYS = ("step_time_median", "step_time_p99", "step_cpu_time_median", "step_cpu_time_p99")


def test_double_integrator_keeps_out_of_the_obstacle():
    m = run_scenario("mpvi_double_integrator", progress=False)["metrics"]
    assert m["min_h"] >= 0.0
    assert m["qp_solved_fraction"] > 0.0  # the barrier was active at some point


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_free_motion_mpvi_safe_and_better_than_the_one_step_baseline():
    m = run_scenario("mpvi_free_motion", progress=False, overrides=["gammas=[5.0]"], via="direct")["metrics"]
    for key in ("mae_mpvi", "mae_baseline", "mae_reduction", "min_h", *TIMING_KEYS):
        assert key in m, key
    assert m["min_h"] >= 0.0  # MPVI never enters the safety sphere
    assert m["min_h_all_controllers"] <= m["min_h"]
    assert 0.0 < m["mae_reduction"] <= 1.0
    assert m["mae_mpvi"] < m["mae_baseline"]
    assert 0.0 < m["step_cpu_time_median"] <= m["step_cpu_time_p99"]


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_guidance_mpvi_passes_and_the_compliance_baseline_gets_stuck():
    # Paper VI's form: the EE point's barrier and a virtual obstacle (the ball seen, not touched)
    overrides = ["protect.robot=tcp", "scene.objects.0.collide=false"]
    m = run_scenario("mpvi_guidance", progress=False, overrides=overrides, via="direct")["metrics"]
    for key in ("mpvi_passed", "baseline_passed", "min_h", *TIMING_KEYS):
        assert key in m, key
    assert m["mpvi_passed"] is True
    assert m["baseline_passed"] is False
    assert m["min_h"] >= 0.0
    assert m["contact_time"] is None and m["safety_passed"] is True


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_guidance_with_the_hand_protected_no_part_of_the_hand_touches_the_ball():
    m = run_scenario("mpvi_guidance", progress=False, via="direct")["metrics"]
    assert m["protected_geometry"] == "hand"
    assert m["safety_passed"] is True and m["contact_time"] == 0.0 and m["min_h"] >= 0.0
    assert m["min_hand_distance"] >= 0.0
    assert m["baseline_contact_time"] > 0.0 and m["baseline_safety_passed"] is False


def test_assembly_camera_reports_the_predictor_errors():
    m = run_scenario("mpvi_assembly_camera", progress=False, overrides=["duration=3.0"], via="direct")[
        "metrics"
    ]
    for key in ("min_h", "force_mae_zero", "force_mae_constant", "force_mae_linear", "linear_beats_constant"):
        assert key in m, key
    assert m["min_h"] >= 0.0
