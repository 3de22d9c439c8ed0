"""``pandahrc bench direct-loop``: the impedance stage on the closed loop, per-cycle spans."""

import json

import numpy as np
import pytest

from pandahrc.bench.direct_loop import STAGES, direct_loop
from pandahrc.cli.main import main
from pandahrc.scenarios.runner import run_scenario

HOLD = ["duration=0.04", "script=[]", "metrics=null"]  # impedance_push's chain, nothing pushes


def test_cli_writes_every_span_and_the_digest(tmp_path, capsys):
    out = tmp_path / "direct.json"
    assert main(["bench", "direct-loop", "--sim-time", "0.04", "--seed", "2", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["cycles"] == 40 and result["sim_time"] == pytest.approx(0.04) and result["seed"] == 2
    assert set(STAGES) == {"plant", "controller", "dynamics", "law", "total"}
    for stage in STAGES:
        assert set(result[stage]) == {"median", "p99"}
        assert 0.0 < result[stage]["median"] <= result[stage]["p99"]
    assert result["reflex_errors"] == []
    assert result["digest"] == direct_loop(0.04, seed=2)["digest"]  # same seed, same cycles
    assert result["digest"] != direct_loop(0.04, seed=3)["digest"]
    assert "controller" in capsys.readouterr().out


def test_digest_is_the_chains_both_ways():
    digest = direct_loop(0.04, seed=2)["digest"]
    for via in ("direct", "nodes"):
        run = run_scenario("impedance_push", seed=2, overrides=HOLD, progress=False, via=via)
        assert run["digest"] == digest, via


def test_digest_covers_the_initial_state_and_every_cycle():
    a, b = direct_loop(0.02), direct_loop(0.021)
    assert a["cycles"] == 20 and b["cycles"] == 21 and a["digest"] != b["digest"]
    with pytest.raises(ValueError, match="sim_time"):
        direct_loop(float(np.nan))
