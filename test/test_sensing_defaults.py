"""Which sensing profile a run uses: --sensing, else $PANDAHRC_SENSING, else the file's key, else ideal."""

from __future__ import annotations

import json

import pytest

from pandahrc.experiments.contact.campaign import load_setup
from pandahrc.experiments.learning.tasks import load_task
from pandahrc.plant.sensing.profile import PROFILE_VARIABLE, profile_names, resolve_name
from pandahrc.scenarios.loader import ScenarioError, list_scenarios, load_scenario
from pandahrc.scenarios.runner import apply_sensing

#: scenarios that are not thesis experiments (and keep the ideal plant by default)
IDEAL_BY_DEFAULT = {"impedance_push", "teach_session", "mpvi_double_integrator"}


@pytest.fixture
def file_defaults(monkeypatch: pytest.MonkeyPatch) -> None:
    """No $PANDAHRC_SENSING (the suite sets it to ideal): the files' own keys decide."""
    monkeypatch.delenv(PROFILE_VARIABLE, raising=False)


def test_every_scenario_says_which_profile_it_uses():
    for name in list_scenarios():
        key = load_scenario(name).get("sensing")
        assert key in profile_names(), name
        assert key == ("ideal" if name in IDEAL_BY_DEFAULT else "panda_measured"), name


def test_command_line_over_environment_over_file_key(monkeypatch: pytest.MonkeyPatch, file_defaults: None):
    assert resolve_name(None, None) == "ideal"
    assert resolve_name(None, "panda_measured") == "panda_measured"
    monkeypatch.setenv(PROFILE_VARIABLE, "ideal")
    assert resolve_name(None, "panda_measured") == "ideal"
    assert resolve_name("panda_measured", "ideal") == "panda_measured"
    monkeypatch.setenv(PROFILE_VARIABLE, "perfect")
    with pytest.raises(ValueError, match="unknown sensing profile 'perfect'"):
        resolve_name(None, "ideal")


def test_scenario_run_takes_the_scenario_key_into_every_plant_block(file_defaults: None):
    spec = load_scenario("stiction_cl_ol")
    assert apply_sensing(spec, None) == "panda_measured"
    assert spec["plant"]["sensing"] == spec["hardware"]["sensing"] == "panda_measured"
    spec = load_scenario("impedance_push")
    assert apply_sensing(spec, None) == "ideal"
    assert apply_sensing(load_scenario("stiction_cl_ol"), "ideal") == "ideal"
    with pytest.raises(ScenarioError, match="unknown sensing profile"):
        apply_sensing(load_scenario("stiction_cl_ol"), "perfect")


def test_the_suite_runs_the_ideal_plant():
    assert apply_sensing(load_scenario("stiction_cl_ol"), None) == "ideal"
    assert load_task("peg_in_hole").plant_config(0).sensing == "ideal"
    assert load_setup(None)["plant"]["sensing"] == "ideal"


def test_tasks_and_the_contact_campaign_default_to_panda_measured(file_defaults: None):
    for name in ("peg_in_hole", "peg_in_hole_stiffer", "snap_fit"):
        task = load_task(name)
        assert task.sensing == "panda_measured", name
        assert task.plant_config(3).sensing == "panda_measured", name
    chosen = load_task("peg_in_hole").with_sensing("ideal")
    assert chosen.sensing == chosen.plant_config(0).sensing == "ideal"
    assert load_task("peg_in_hole").with_sensing(None).sensing == "panda_measured"
    assert load_setup(None)["plant"]["sensing"] == "panda_measured"
    assert load_setup(None, "ideal")["plant"]["sensing"] == "ideal"


@pytest.mark.slow
def test_scenario_run_json_says_which_profile_ran(tmp_path):
    from pandahrc.cli.main import main

    out = tmp_path / "run.json"
    args = ["scenario", "run", "contact_peg_collision", "--set", "episode.duration=0.6", "--quiet"]
    assert main([*args, "--sensing", "panda_measured", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["sensing"] == "panda_measured"
    assert main([*args, "--json", str(out)]) == 0  # the suite's $PANDAHRC_SENSING over the file's key
    assert json.loads(out.read_text())["sensing"] == "ideal"


def test_scenario_list_shows_each_default_profile(capsys):
    from pandahrc.cli.main import main

    assert main(["scenario", "list"]) == 0
    rows = {line.split()[0]: line.split()[1] for line in capsys.readouterr().out.splitlines()}
    assert rows["stiction_cl_ol"] == rows["contact_peg_collision"] == "panda_measured"
    assert rows["impedance_push"] == "ideal"
    assert set(rows) == set(list_scenarios())


@pytest.mark.slow
def test_experiments_on_the_stiction_node_run_the_chosen_profile_both_ways():
    from pandahrc.scenarios.runner import run_scenario

    shortened = ["params.duration=1.2", "params.skip=0.2", "params.min_bin_samples=5"]
    digests = {}
    for via in ("direct", "nodes"):
        for sensing in ("ideal", "panda_measured"):
            run = run_scenario(
                "stiction_friction_dispersion",
                seed=3,
                overrides=shortened,
                progress=False,
                via=via,
                sensing=sensing,
            )
            assert run["sensing"] == sensing
            digests[via, sensing] = run["digest"]
    assert digests["direct", "ideal"] == digests["nodes", "ideal"]
    assert digests["direct", "panda_measured"] == digests["nodes", "panda_measured"]
    assert digests["direct", "ideal"] != digests["direct", "panda_measured"]
