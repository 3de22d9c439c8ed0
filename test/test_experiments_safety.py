"""Papers IV and V's experiments through the nodes and on the direct loop: same digest, same
metrics (but the filters' wall-clock solve times), and the results the papers claim: the
filtered egg run keeps h >= 0 and never touches the egg while the baseline presses on it; the
null-space filter keeps the elbow's h >= 0 with the EE where it was while the baseline enters
the head's protective distance."""

from __future__ import annotations

import pytest

from pandahrc.scenarios.runner import run_scenario

SHORT = ["duration=1.0", "params.compare_baseline=false"]


def _without_wall_clock(metrics: dict) -> dict:
    return {k: v for k, v in metrics.items() if "solve_time" not in k and "solve_cpu_time" not in k}


def _both_ways(overrides: list[str], name: str = "cbf_egg_guidance") -> tuple[dict, dict]:
    direct = run_scenario(name, overrides=overrides, progress=False, via="direct")
    nodes = run_scenario(name, overrides=overrides, progress=False, via="nodes")
    assert (direct["via"], nodes["via"]) == ("direct", "nodes")
    assert direct["digest"] == nodes["digest"] and len(direct["digest"]) == 64
    assert _without_wall_clock(direct["metrics"]) == _without_wall_clock(nodes["metrics"])
    return direct, nodes


def test_egg_same_digest_and_metrics_both_ways() -> None:
    direct, _ = _both_ways(SHORT)
    m = direct["metrics"]
    assert m["filter_enabled"] and m["protected_geometry"] == "hand"
    assert m["qp_solves"] == m["constraint_active_time"] * 1000  # a QP exactly on the active cycles
    assert m["min_tank_energy"] >= m["tank_floor"] and m["fallback_count"] == 0


@pytest.mark.slow
def test_egg_filtered_run_keeps_off_the_egg_and_the_baseline_presses_it_both_ways() -> None:
    direct, _ = _both_ways(["duration=2.6"])
    m = direct["metrics"]
    assert m["h_nonnegative"] and m["min_h"] >= 0.0 and m["contact_time"] == 0.0 and m["passed"]
    assert m["constraint_active_time"] > 0.5 and m["fallback_count"] == 0
    assert m["min_tank_energy"] >= m["tank_floor"]
    assert m["baseline_contact_time"] > 0.1 and m["baseline_min_h"] < 0.0 and not m["baseline_passed"]
    assert m["baseline_digest"] != direct["digest"]


def test_head_same_digest_and_metrics_both_ways() -> None:
    direct, _ = _both_ways(["duration=1.0", "params.compare_baseline=false"], "cbf_head_nullspace")
    m = direct["metrics"]
    assert m["filter_enabled"] and m["nullspace_motion"] and m["fallback_count"] == 0
    assert m["qp_solves"] == round(m["constraint_active_time"] * 1000)
    assert m["h_nonnegative"] and m["min_tank_energy"] >= m["tank_floor"]


@pytest.mark.slow
def test_head_filter_keeps_the_elbow_off_with_the_ee_where_it_was_both_ways() -> None:
    direct, _ = _both_ways(["duration=2.2"], "cbf_head_nullspace")
    m = direct["metrics"]
    assert m["h_nonnegative"] and m["min_h"] >= 0.0 and m["fallback_count"] == 0
    assert m["constraint_active_time"] > 0.3 and m["min_tank_energy"] >= m["tank_floor"]
    assert m["ee_deviation"] < 1e-3  # the null-space correction leaves the EE where it was
    assert m["baseline_min_h"] < 0.0 and not m["baseline_h_nonnegative"]
    # the head is a colliding scene object: no robot geom touched it, with or without the filter
    assert m["contact_time"] == 0.0 and m["passed"] and m["min_surface_distance"] > 0.05
    assert m["baseline_contact_time"] == 0.0 and not m["baseline_passed"]
    assert m["no_nullspace_q_mid_distance_final"] > m["q_mid_distance_final"]  # the posture task works


@pytest.mark.parametrize(
    ("name", "duration", "qp_solves"), [("cbf_egg_guidance", "1.8", 158), ("cbf_head_nullspace", "1.4", 96)]
)
def test_filters_on_daqp_run_both_ways_and_follow_the_proxsuite_run(name, duration, qp_solves) -> None:
    """``params.solver: daqp`` reaches the node and the direct stage: both ways the same digest; the
    same QP count as the proxsuite run and its h within 1e-9 (the solvers' minimisers differ by
    ~1e-9, so the joint states differ in the last bits and the digests differ)."""
    short = [f"duration={duration}", "params.compare_baseline=false"]
    daqp, _ = _both_ways([*short, "params.solver=daqp"], name)
    prox = run_scenario(name, overrides=short, progress=False, via="direct")
    m, ref = daqp["metrics"], prox["metrics"]
    assert (m["qp_solves"], ref["qp_solves"]) == (qp_solves, qp_solves) and m["fallback_count"] == 0
    assert m["min_h"] == pytest.approx(ref["min_h"], abs=1e-9) and m["h_nonnegative"]
    assert m["min_tank_energy"] >= m["tank_floor"]


def test_nullspace_filter_in_closed_form_runs_both_ways_and_follows_the_proxsuite_run() -> None:
    """``params.solver: closed_form`` (the two-variable QP's exact minimiser) reaches the node and
    the direct stage: both ways the same digest, the proxsuite run's QP count and its h within
    1e-9 (the minimisers differ by ~1e-9, as daqp's do)."""
    short = ["duration=1.4", "params.compare_baseline=false"]
    closed, _ = _both_ways([*short, "params.solver=closed_form"], "cbf_head_nullspace")
    prox = run_scenario("cbf_head_nullspace", overrides=short, progress=False, via="direct")
    m, ref = closed["metrics"], prox["metrics"]
    assert m["qp_solves"] == ref["qp_solves"] == 96 and m["fallback_count"] == 0
    assert m["min_h"] == pytest.approx(ref["min_h"], abs=1e-9) and m["h_nonnegative"]
    assert m["min_tank_energy"] >= m["tank_floor"]
