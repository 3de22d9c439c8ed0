"""``pandahrc bench cbf-step`` on short runs: both versions timed in the loop and on replayed
inputs, same activity on every replayed step, outputs equal within the QP tolerance; the Cartesian
filter with the hand rows in the loop keeps h >= 0 without fallback; proxsuite and daqp side by
side, in the loop and replayed."""

from __future__ import annotations

import pytest

from pandahrc.bench.cbf_step import run


@pytest.mark.slow
def test_bench_reports_before_after_and_agreement():
    out = run(egg_duration=1.8, head_duration=2.0, seed=0, progress=False)
    for name in ("cartesian", "nullspace"):
        r = out[name]
        rp = r["replay"]
        assert rp["active_steps"] > 20, (name, rp["active_steps"])  # the constraint really was active
        assert rp["steps_with_different_active_or_fallback"] == 0
        for key in ("all", "active", "whole_compute"):
            assert rp[key]["after"]["median"] > 0 and rp[key]["before"]["median"] > 0
            assert rp[key]["ratio"]["median"] == rp[key]["after"]["median"] / rp[key]["before"]["median"]
        assert max(rp["max_abs_difference"].values()) < 1e-5
        il = r["in_loop"]
        assert (
            il["before"]["min_h"] == il["after"]["min_h"]
            or abs(il["before"]["min_h"] - il["after"]["min_h"]) < 1e-9
        )
        assert il["after"]["fallback_count"] == 0 and il["before"]["fallback_count"] == 0
        # the same filter on each QP solver, side by side in the same run
        sv = r["solvers"]
        assert sv["in_loop"]["proxsuite"] is il["after"]
        daqp, prox = sv["in_loop"]["daqp"], sv["in_loop"]["proxsuite"]
        assert daqp["fallback_count"] == 0 and abs(daqp["min_h"] - prox["min_h"]) < 1e-9
        assert sv["in_loop"]["ratio"]["all"]["median"] == daqp["all"]["median"] / prox["all"]["median"]
        sr = sv["replay"]
        assert sr["active_steps"] == rp["active_steps"] and sr["steps_with_different_active_or_fallback"] == 0
        for key in ("all", "active", "whole_compute"):
            assert sr[key]["ratio"]["median"] == sr[key]["daqp"]["median"] / sr[key]["proxsuite"]["median"]
        assert max(sr["max_abs_difference"].values()) < 1e-5
    # the null-space QP solved in closed form: the same run, the same minimiser
    cf = out["nullspace"]["closed_form"]
    assert cf["in_loop"]["proxsuite"] is out["nullspace"]["in_loop"]["after"]
    closed, prox = cf["in_loop"]["closed_form"], cf["in_loop"]["proxsuite"]
    assert closed["fallback_count"] == 0 and abs(closed["min_h"] - prox["min_h"]) < 1e-9
    cr = cf["replay"]
    assert cr["active_steps"] == out["nullspace"]["replay"]["active_steps"]
    assert cr["steps_with_different_active_or_fallback"] == 0
    assert max(cr["max_abs_difference"].values()) < 1e-5
    assert (
        cr["active"]["ratio"]["median"]
        == cr["active"]["closed_form"]["median"] / cr["active"]["proxsuite"]["median"]
    )
    assert "closed_form" not in out["cartesian"]
    hand = out["cartesian"]["in_loop"]["hand"]
    assert hand["min_h"] >= 0.0 and hand["fallback_count"] == 0 and hand["all"]["median"] > 0
    ratio = out["cartesian"]["in_loop"]["hand_ratio"]["all"]["median"]
    assert ratio == hand["all"]["median"] / out["cartesian"]["in_loop"]["after"]["all"]["median"]
    assert "hand" not in out["nullspace"]["in_loop"]
