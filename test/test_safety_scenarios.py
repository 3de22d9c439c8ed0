"""Egg scenario (Paper IV Sec. 4) with protected geometry: the TCP sphere reproduces the paper's form
bit for bit (the joint-state digest of the paper's form: a point egg, D_s in params), the hand and
finger capsules keep a moved egg untouched where the TCP barrier lets the hand press on it, and
the shipped scenario passes on h >= 0 and no contact while its baseline touches."""

from __future__ import annotations

import copy

import proxsuite
import pytest

from pandahrc.experiments.safety.egg import cbf_egg_guidance, egg_protection, egg_trial
from pandahrc.scenarios.context import ScenarioContext
from pandahrc.scenarios.loader import load_scenario

SHIPPED = load_scenario("cbf_egg_guidance")
#: the hardware's sha256 of the joint-state stream of the paper's form (TCP point, D_s = 0.05 m
#: from the egg centre, filter on, seed 0, 3.0 s, the direct closed loop); a regression value:
#: the plant, the model, the stages or the filter changing any bit of the run changes it.
#: proxsuite loads the build for the CPU's widest vector instructions, and its AVX2 and AVX-512
#: builds round the filter's QP differently, so there is one value per build (the same code gives
#: both)
PAPERS_DIGEST_3S_BY_BUILD = {
    "proxsuite_pywrap_avx2": "866fe4d772f34eeaf6634dad5cf51484cb647845c8ea1a785fbf8b6f243be402",
    "proxsuite_pywrap_avx512": "5280f8b7f6d0b08cf89c887c9231e132ba29e1b49f82089802228968ec76bcd5",
}
PROXSUITE_BUILD = getattr(getattr(proxsuite, "_submodule", None), "__name__", "").rsplit(".", 1)[-1]
#: the egg 3 cm further along x and 2 cm higher: the palm meets it while the TCP keeps D_s
MOVED_EGG = [0.337, 0.125, 0.39]


def _spec(duration: float, robot: str | None, egg: list[float] | None = None) -> dict:
    spec = copy.deepcopy(SHIPPED)
    spec["duration"] = duration
    spec["params"]["compare_baseline"] = False
    if egg is not None:
        spec["scene"]["objects"][0]["pos"] = list(egg)
    if robot is None:  # the paper's form: the egg a point, D_s = r_rb + r_o in params
        centre = spec["scene"]["objects"][0]["pos"]
        del spec["protect"]
        spec["params"]["egg"] = {"position": list(centre), "radius": 0.0}
        spec["params"]["safety_distance"] = 0.05
    else:
        spec["protect"]["robot"] = robot
    return spec


def _run(spec: dict, seed: int = 0, enabled: bool = True) -> dict:
    return egg_trial(ScenarioContext("cbf_egg_guidance", spec, seed=seed, progress=False), enabled, "direct")


@pytest.mark.slow
def test_tcp_sphere_reproduces_the_papers_scenario_digest():
    reference = PAPERS_DIGEST_3S_BY_BUILD.get(PROXSUITE_BUILD)
    if reference is None:
        pytest.skip(f"no reference digest for proxsuite's {PROXSUITE_BUILD or 'unknown'} build")
    papers = _run(_spec(3.0, None))
    tcp = _run(_spec(3.0, "tcp"))
    assert papers["_digest"] == reference
    assert tcp["_digest"] == reference
    for key in ("min_h", "min_distance_minus_ds", "constraint_active_time", "qp_solves", "min_tank_energy"):
        assert tcp[key] == papers[key], key
    assert papers["constraint_active_time"] > 1.0  # the digest covers the active filter
    assert papers["protected_geometry"] == "tcp" and tcp["protected_geometry"] == "tcp"


@pytest.mark.slow
def test_moved_egg_is_pressed_with_the_tcp_barrier_and_untouched_with_the_hand():
    tcp = _run(_spec(2.6, "tcp", MOVED_EGG), seed=23)
    assert tcp["contact_time"] > 0.2 and tcp["min_hand_distance"] < 0.0  # the hand presses the egg
    assert tcp["h_nonnegative"] and tcp["min_distance_minus_ds"] > 0.01  # while the TCP row is "safe"
    assert tcp["min_h_hand"] < 0.0 and not tcp["passed"]
    assert tcp["objects"]["egg"]["contact_time"] == tcp["contact_time"]
    hand = _run(_spec(2.6, "hand", MOVED_EGG), seed=23)
    assert hand["contact_time"] == 0.0 and hand["min_hand_distance"] > 0.005
    assert hand["h_nonnegative"] and hand["min_h_hand"] >= 0.0 and hand["passed"]
    assert hand["min_h"] == hand["min_h_hand"]  # the protected rows are the hand's
    assert hand["fallback_count"] == 0 and hand["min_tank_energy"] >= hand["tank_floor"]


@pytest.mark.slow
def test_shipped_scenario_passes_on_h_and_contact_and_its_baseline_touches():
    spec = copy.deepcopy(SHIPPED)
    spec["duration"] = 2.6
    ctx = ScenarioContext("cbf_egg_guidance", spec, seed=0, progress=False, via="direct")
    out = cbf_egg_guidance(ctx)
    m = out.metrics
    assert m["protected_geometry"] == "hand"
    assert m["passed"] and m["h_nonnegative"] and m["contact_time"] == 0.0
    assert m["min_hand_distance"] > 0.01 and m["constraint_active_time"] > 0.5
    assert m["fallback_count"] == 0 and m["min_tank_energy"] >= m["tank_floor"]
    assert m["baseline_contact_time"] > 0.1 and m["baseline_min_hand_distance"] < 0.0
    assert not m["baseline_passed"] and m["baseline_min_h"] < 0.0
    assert out.digest is not None and len(out.digest) == 64 and "_digest" not in m
    assert not any(k.startswith("baseline__") for k in m) and len(m["baseline_digest"]) == 64
    assert out.sim_duration == pytest.approx(5.2)


def test_protection_declaration_drives_filter_and_metric_objects():
    geometry, objects, bodies = egg_protection(ScenarioContext("x", _spec(1.0, "hand")))
    assert geometry is not None and geometry.name == "hand" and objects == bodies
    (egg,) = objects
    assert egg.radius == 0.025 and egg.center.tolist() == SHIPPED["scene"]["objects"][0]["pos"]
    geometry, (point,), (body,) = egg_protection(ScenarioContext("x", _spec(1.0, None)))
    assert geometry is None and point.radius == 0.0 and body.radius == 0.025  # barrier point, true body
    bad = _spec(1.0, "hand")
    bad["protect"]["objects"] = ["cup"]
    with pytest.raises(ValueError, match=r"protect.objects \['cup'\] are not scene objects"):
        egg_protection(ScenarioContext("x", bad))
