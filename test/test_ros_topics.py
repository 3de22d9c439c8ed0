"""Names of the suite: the hidden-name rule the recorder and the CLI's listings share."""

from __future__ import annotations

import pytest

from pandahrc.ros import topics
from pandahrc.ros.topics import is_hidden


@pytest.mark.parametrize(
    "name",
    ["/_pandahrc_cli_12/get_parameters", "/_hidden", "/a/_b", "_x", "/a/_b/c", "/ns/_node/set_parameters"],
)
def test_a_name_with_a_token_starting_with_underscore_is_hidden(name: str) -> None:
    assert is_hidden(name)


@pytest.mark.parametrize("name", ["/joint_states", "/a_b/c_", "/hardware/error_recovery", "/", ""])
def test_an_underscore_inside_a_token_does_not_hide_it(name: str) -> None:
    assert not is_hidden(name)


def test_no_topic_of_the_suite_is_hidden() -> None:
    names = [v for k, v in vars(topics).items() if k.isupper() and isinstance(v, str) and v.startswith("/")]
    assert len(names) > 20
    assert not [name for name in names if is_hidden(name)]
