"""The direct closed loop gives the node chain's joint-state stream and metrics bit for bit,
and refuses what it cannot run with the reason."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from pandahrc.experiments.closed_loop import checked_values, run_closed_loop
from pandahrc.scenarios.loader import ScenarioError
from pandahrc.scenarios.runner import run_scenario

SHORT = ["duration=1.4", "script.0.t=0.4", "script.0.duration=0.5"]


def test_impedance_push_same_digest_and_metrics_both_ways() -> None:
    direct = run_scenario("impedance_push", seed=5, overrides=SHORT, progress=False, via="direct")
    nodes = run_scenario("impedance_push", seed=5, overrides=SHORT, progress=False, via="nodes")
    assert (direct["via"], nodes["via"]) == ("direct", "nodes")
    assert direct["digest"] == nodes["digest"]
    assert direct["metrics"] == nodes["metrics"]
    assert direct["sim_duration"] == nodes["sim_duration"]
    assert direct["metrics"]["samples"] > 0 and direct["metrics"]["peak_deflection"] > 0.01


def test_another_seed_changes_the_stream() -> None:
    a = run_scenario("impedance_push", seed=5, overrides=SHORT, progress=False, via="direct")
    b = run_scenario("impedance_push", seed=6, overrides=SHORT, progress=False, via="direct")
    assert a["digest"] != b["digest"]


def test_refusals() -> None:
    with pytest.raises(ScenarioError, match="runs its own offline loop"):
        run_scenario("mpvi_double_integrator", via="direct", progress=False)
    with pytest.raises(ScenarioError, match="lockstep only"):
        run_scenario("impedance_push", mode="realtime", via="direct", progress=False)
    with pytest.raises(ScenarioError, match="via must be one of nodes, direct"):
        run_scenario("impedance_push", via="sideways", progress=False)
    with pytest.raises(ValueError, match="this scenario also has viewer"):
        run_closed_loop({}, [("viewer", {})], 0.01)
    with pytest.raises(ValueError, match="no parameter 'stifness'"):
        checked_values("cartesian_impedance_controller", {"stifness": 1.0})
    with pytest.raises(ValueError, match=r"translational_stiffness must be in \[0.0, 5000.0\], got 1e\+20"):
        checked_values("cartesian_impedance_controller", {"translational_stiffness": 1e20})


def test_cli_via_direct_writes_via(tmp_path: Path) -> None:
    out = tmp_path / "push.json"
    cmd = [sys.executable, "-m", "pandahrc.cli.main", "scenario", "run", "impedance_push", "--via", "direct"]
    done = subprocess.run(
        [
            *cmd,
            "--set",
            "duration=0.5",
            "--set",
            "script.0.t=0.1",
            "--set",
            "script.0.duration=0.2",
            "--json",
            str(out),
            "--quiet",
        ],
        capture_output=True,
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(out.read_text())["via"] == "direct"
    bad_cmd = [
        sys.executable,
        "-m",
        "pandahrc.cli.main",
        "scenario",
        "run",
        "mpvi_double_integrator",  # model only: no plant to run through the nodes
        "--via",
        "direct",
    ]
    bad = subprocess.run(bad_cmd, capture_output=True, text=True)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


GUIDED = """
kind: chain
duration: 1.2
scene: {floor: true}
hardware: {wait_for_applied_wrench: true}
nodes:
  - type: cartesian_impedance_controller
    parameters: {translational_stiffness: 300.0}
  - type: human_operator
    parameters:
      {profile: operator_1, engage_at: 0.1, release_at: 0.8, displacement: [0.0, 0.08, 0.0], seed: 4}
"""


def test_a_person_guiding_the_hand_same_digest_both_ways(tmp_path: Path) -> None:
    path = tmp_path / "guided.yaml"
    path.write_text(GUIDED)
    direct = run_scenario(str(path), seed=2, progress=False, via="direct")
    nodes = run_scenario(str(path), seed=2, progress=False, via="nodes")
    assert direct["digest"] == nodes["digest"]
    assert direct["sim_duration"] == nodes["sim_duration"] == pytest.approx(1.2)
    alone = tmp_path / "alone.yaml"
    alone.write_text(GUIDED.replace("engage_at: 0.1", "engage_at: -1.0"))
    assert run_scenario(str(alone), seed=2, progress=False, via="direct")["digest"] != direct["digest"]
    unwaited = tmp_path / "unwaited.yaml"
    unwaited.write_text(GUIDED.replace("wait_for_applied_wrench: true", "wait_for_applied_wrench: false"))
    with pytest.raises(ScenarioError, match="does not wait for the operator"):
        run_scenario(str(unwaited), progress=False, via="direct")


STICTION = """
kind: chain
duration: 0.9
scene: {floor: false}
hardware: {q0: [0.0, -0.79, 0.0, -2.36, 0.0, 1.57, 0.0]}
nodes:
  - type: stiction_nullspace_controller
    parameters:
      goal: [0.2, -0.6, 0.1, -2.2, 0.0, 1.7, 0.2]
      duration: 0.7
      alpha: 0.3
      solver: inline
"""


def test_paper1_point_to_point_same_digest_both_ways(tmp_path: Path) -> None:
    path = tmp_path / "p2p.yaml"
    path.write_text(STICTION)
    direct = run_scenario(str(path), seed=1, progress=False, via="direct")
    nodes = run_scenario(str(path), seed=1, progress=False, via="nodes")
    assert direct["digest"] == nodes["digest"]
    still = tmp_path / "still.yaml"
    still.write_text(STICTION.replace("goal: [0.2, -0.6, 0.1, -2.2, 0.0, 1.7, 0.2]", "goal: []"))
    assert run_scenario(str(still), seed=1, progress=False, via="direct")["digest"] != direct["digest"]
    worker = tmp_path / "worker.yaml"
    worker.write_text(STICTION.replace("solver: inline", "solver: worker"))
    with pytest.raises(ScenarioError, match="needs solver: inline"):
        run_scenario(str(worker), progress=False, via="direct")
