"""Finding, loading and overriding scenario YAML files.

``--set a.b.c=value`` replaces an existing nested value (``value`` is parsed as YAML, so
``--set params.gamma=5`` gives a number and ``--set plant.q0=[0,0,0,-1,0,1,0]`` a list). A
path that does not exist in the scenario is refused (typos must not pass silently), except
below a mapping named ``params``, ``plant`` or ``scene``, which accept new keys.
"""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any

import yaml

from pandahrc.ros.yaml_values import load_yaml

OPEN_SECTIONS = ("params", "plant", "scene", "hardware")


class ScenarioError(ValueError):
    """A scenario that cannot be loaded or overridden; the message says why."""


def config_dir() -> Path:
    """``$PANDAHRC_CONFIG``, else the package's share dir (colcon install), else the source tree."""
    env = os.environ.get("PANDAHRC_CONFIG")
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent.parent.parent / "config"
    if here.is_dir():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("pandahrc")) / "config"
    except Exception:  # noqa: BLE001 - ament index absent or package not installed
        return here


def scenario_dir() -> Path:
    return config_dir() / "scenarios"


def list_scenarios() -> dict[str, str]:
    """name -> one-line description."""
    out = {}
    for path in sorted(scenario_dir().glob("*.yaml")):
        with open(path) as f:
            data = load_yaml(f) or {}
        out[path.stem] = (
            str(data.get("description", "")).strip().splitlines()[0] if data.get("description") else ""
        )
    return out


def load_scenario(name_or_path: str) -> dict[str, Any]:
    path = Path(name_or_path)
    if not path.suffix:
        path = scenario_dir() / f"{name_or_path}.yaml"
    if not path.is_file():
        known = ", ".join(list_scenarios())
        raise ScenarioError(f"no scenario {name_or_path!r} (known: {known})")
    with open(path) as f:
        data = load_yaml(f)
    if not isinstance(data, dict):
        raise ScenarioError(f"{path}: a scenario must be a YAML mapping")
    data.setdefault("name", path.stem)
    return data


def apply_overrides(spec: dict[str, Any], assignments: list[str]) -> dict[str, Any]:
    """Return a copy of ``spec`` with every ``key.path=value`` applied."""
    out = copy.deepcopy(spec)
    for item in assignments:
        if "=" not in item:
            raise ScenarioError(f"--set needs key=value, got {item!r}")
        key, raw = item.split("=", 1)
        parts = [p for p in key.strip().split(".") if p]
        if not parts:
            raise ScenarioError(f"--set needs a key, got {item!r}")
        try:
            value = load_yaml(raw)
        except yaml.YAMLError as exc:
            raise ScenarioError(f"--set {key}: value {raw!r} is not valid YAML ({exc})") from None
        node: Any = out
        for i, part in enumerate(parts[:-1]):
            if isinstance(node, list) and part.isdigit() and int(part) < len(node):
                node = node[int(part)]
                continue
            if not isinstance(node, dict):
                raise ScenarioError(f"--set {key}: {'.'.join(parts[:i])!r} is not a mapping")
            if part not in node:
                if part in OPEN_SECTIONS and i == 0 or (i > 0 and parts[0] in OPEN_SECTIONS):
                    node[part] = {}
                else:
                    raise ScenarioError(f"--set {key}: unknown key {part!r} (known: {sorted(node)})")
            node = node[part]
        last = parts[-1]
        if isinstance(node, list) and last.isdigit() and int(last) < len(node):
            node[int(last)] = value
            continue
        if not isinstance(node, dict):
            raise ScenarioError(f"--set {key}: parent is not a mapping")
        if last not in node and parts[0] not in OPEN_SECTIONS:
            raise ScenarioError(f"--set {key}: unknown key {last!r} (known: {sorted(node)})")
        node[last] = value
    return out
