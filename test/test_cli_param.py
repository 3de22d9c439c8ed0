"""``pandahrc param``'s pure parts: how a params file is read for one node, how a descriptor is
printed (the verbs against running nodes are in test_cli.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType

from pandahrc.cli.errors import CliError
from pandahrc.cli.param import describe_lines, file_parameters


def _file(tmp_path: Path, text: str) -> str:
    path = tmp_path / "params.yaml"
    path.write_text(text)
    return str(path)


def test_a_nodes_own_entry_overrides_the_wildcard_and_nesting_makes_dotted_names(tmp_path: Path) -> None:
    text = (
        "/**:\n  ros__parameters:\n    a: 1\n    b: 2\n"
        "/imp:\n  ros__parameters:\n    b: 3.5\n    gains: {k: 1e-6, d: [1, 2]}\n"
        "other:\n  ros__parameters:\n    a: 9\n"
    )
    expected = {"a": 1, "b": 3.5, "gains.k": 1e-6, "gains.d": [1, 2]}
    assert file_parameters(_file(tmp_path, text), "/imp") == expected
    assert file_parameters(_file(tmp_path, text), "/other") == {"a": 9, "b": 2}


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("[1, 2", "is not YAML"),
        ("- a\n- b\n", "maps node names"),
        ("/imp: 3\n", "no ros__parameters mapping"),
        ("/imp:\n  parameters: {a: 1}\n", "no ros__parameters mapping"),
        ("/else:\n  ros__parameters: {a: 1}\n", "has no parameters for /imp"),
    ],
)
def test_a_file_that_gives_the_node_nothing_is_refused_with_the_reason(
    tmp_path: Path, text: str, reason: str
) -> None:
    with pytest.raises(CliError, match=reason):
        file_parameters(_file(tmp_path, text), "/imp")


def test_a_missing_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(CliError, match="cannot read .*No such file"):
        file_parameters(str(tmp_path / "none.yaml"), "/imp")


def test_a_descriptor_is_printed_as_ros2_param_describe_does() -> None:
    d = ParameterDescriptor(
        name="k",
        type=ParameterType.PARAMETER_DOUBLE,
        description="a gain [N/m]",
        read_only=True,
        additional_constraints="a finite number in [0.0, 5.0]",
    )
    d.floating_point_range = [FloatingPointRange(from_value=0.0, to_value=5.0, step=0.5)]
    assert describe_lines(d) == [
        "Parameter name: k",
        "  Type: double",
        "  Description: a gain [N/m]",
        "  Constraints:",
        "    Read only: true",
        "    Min value: 0.0",
        "    Max value: 5.0",
        "    Step: 0.5",
        "    Additional constraints: a finite number in [0.0, 5.0]",
    ]
    bare = ParameterDescriptor(name="n", type=ParameterType.PARAMETER_STRING_ARRAY)
    assert describe_lines(bare) == ["Parameter name: n", "  Type: string array", "  Constraints:"]
