"""``pandahrc bench mpvi-qp`` on a tiny recording: the solvers on the recorded QPs (the warm daqp
model among them, as exact as quadprog) and the whole step on proxsuite and daqp side by side."""

from __future__ import annotations

import json

from pandahrc.cli.main import main


def test_bench_reports_both_solvers_side_by_side(tmp_path):
    out = tmp_path / "mpvi_qp.json"
    assert main(["bench", "mpvi-qp", "--sim-time", "0.2", "--no-progress", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["problems"] > 100 and data["variables"] == 30
    solvers = data["solvers"]
    assert {"proxsuite_warm", "daqp", "daqp_warm"} <= set(solvers)
    for name in ("daqp", "daqp_warm"):
        assert solvers[name]["failures"] == 0 and solvers[name]["max_distance_to_quadprog"] < 1e-12
    in_loop = data["solvers_in_loop"]
    assert in_loop["proxsuite"] == data["step_breakdown"]
    prox, daqp = in_loop["proxsuite"], in_loop["daqp"]
    assert prox["steps"] == daqp["steps"] == 200 and prox["fallbacks"] == daqp["fallbacks"] == 0
    assert daqp["active_fraction"] > 0.5
    for scope in ("step_cpu_time_all", "step_cpu_time_active"):
        for stat in ("median", "p99"):
            assert in_loop["ratio"][scope][stat] == daqp[scope][stat] / prox[scope][stat]
    qp = in_loop["ratio"]["active_steps"]["qp"]["median"]
    assert qp == daqp["active_steps"]["qp"]["median"] / prox["active_steps"]["qp"]["median"]
