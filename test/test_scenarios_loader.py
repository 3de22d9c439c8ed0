"""Scenario YAML loading and --set overrides."""

import pytest

from pandahrc.scenarios.loader import ScenarioError, apply_overrides, list_scenarios, load_scenario


def test_impedance_push_is_listed_and_loads():
    assert "impedance_push" in list_scenarios()
    spec = load_scenario("impedance_push")
    assert spec["script"][0]["force"] == [15.0, 0.0, 0.0]


def test_set_overrides_nested_values_parsed_as_yaml():
    spec = load_scenario("impedance_push")
    out = apply_overrides(spec, ["duration=2.5", "script.0.force=[0, 10, 0]", "params.new_key=3"])
    assert out["duration"] == 2.5
    assert out["script"][0]["force"] == [0, 10, 0]
    assert out["params"]["new_key"] == 3
    assert spec["duration"] == 5.0  # the original is untouched


@pytest.mark.parametrize(
    "item, match",
    [("durration=1", "unknown key"), ("duration", "key=value"), ("nodes.0.typo.x=1", "unknown key")],
)
def test_bad_overrides_are_refused(item, match):
    with pytest.raises(ScenarioError, match=match):
        apply_overrides(load_scenario("impedance_push"), [item])


def test_unknown_scenario_names_the_known_ones():
    with pytest.raises(ScenarioError, match="impedance_push"):
        load_scenario("no_such_scenario")


def test_summary_json_is_strict(tmp_path):
    import json
    import math

    import numpy as np

    from pandahrc.scenarios.runner import write_summary

    write_summary({"a": math.inf, "b": [np.float64(1.5), math.nan], "c": np.arange(2)}, tmp_path / "s.json")
    assert json.loads((tmp_path / "s.json").read_text()) == {"a": None, "b": [1.5, None], "c": [0, 1]}


def test_set_reads_exponent_floats_as_ros_does():
    spec = apply_overrides(load_scenario("mpvi_force_prediction"), ["params.solver_eps=1e-6", "duration=5e0"])
    assert spec["params"]["solver_eps"] == 1e-6 and isinstance(spec["params"]["solver_eps"], float)
    assert spec["duration"] == 5.0
