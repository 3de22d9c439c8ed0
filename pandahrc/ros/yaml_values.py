"""YAML read the way ROS 2 reads parameter values: ``1e-6`` is a float.

PyYAML's ``safe_load`` follows YAML 1.1, whose float pattern needs a dot and a signed exponent,
so ``1e-6`` and ``5e3`` come back as strings, while rcl's parameter-file parser (and YAML 1.2)
reads them as doubles. :func:`load_yaml` is ``safe_load`` with the YAML 1.2 float pattern added,
so scenario files, ``--set`` values, launch files and ``pandahrc param set`` values agree with
``--params-file``.
"""

from __future__ import annotations

import re
from typing import IO, Any

import yaml


class RosSafeLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` whose floats also match ``[-+]?(digits)(.digits)?[eE][-+]?digits``."""


RosSafeLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+
        |[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def load_yaml(source: str | bytes | IO[str] | IO[bytes]) -> Any:
    """``yaml.safe_load`` with ROS 2's reading of exponent floats (``1e-6`` -> 1e-06)."""
    return yaml.load(source, Loader=RosSafeLoader)  # noqa: S506 - a SafeLoader subclass
