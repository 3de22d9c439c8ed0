"""pandahrc.ros.yaml_values: YAML values as ROS 2 reads them (exponent floats are floats)."""

import io

import pytest
import yaml

from pandahrc.ros.yaml_values import load_yaml


@pytest.mark.parametrize(
    ("text", "value"),
    [("1e-6", 1e-6), ("5e3", 5000.0), ("-1.5E+2", -150.0), ("2.0e-5", 2e-5), ("1.0", 1.0), (".5", 0.5)],
)
def test_exponent_and_plain_floats_are_floats(text, value):
    out = load_yaml(text)
    assert isinstance(out, float) and out == value


@pytest.mark.parametrize(
    ("text", "value"),
    [("3", 3), ("1_000", 1000), ("true", True), ("abc", "abc"), ("1.2.3", "1.2.3"), ("e5", "e5"), ("", None)],
)
def test_everything_else_reads_as_safe_load_does(text, value):
    assert load_yaml(text) == value == yaml.safe_load(text)
    assert type(load_yaml(text)) is type(yaml.safe_load(text))


def test_nested_values_streams_and_the_global_loader_is_untouched():
    assert load_yaml(io.StringIO("params: {solver_eps: 1e-6, gains: [1e2, 2]}")) == {
        "params": {"solver_eps": 1e-6, "gains": [100.0, 2]}
    }
    assert yaml.safe_load("1e-6") == "1e-6"  # PyYAML's own SafeLoader keeps YAML 1.1


def test_unsafe_tags_are_still_refused():
    with pytest.raises(yaml.constructor.ConstructorError):
        load_yaml("!!python/object/apply:os.system ['true']")
