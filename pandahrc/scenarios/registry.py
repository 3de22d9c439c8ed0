"""The experiments and metrics a scenario file may name.

A scenario YAML says ``kind: NAME`` (the experiment that runs it; ``chain`` by default) and,
for a chain, ``metrics: NAME``. Only the names below are accepted: a scenario file is data, so
it never chooses a module or a function to import (a file shared by someone else cannot run
code). Each name maps to a fixed ``module:function`` here, imported only when it is used.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from pandahrc.scenarios.context import ScenarioFunction
from pandahrc.scenarios.loader import ScenarioError

#: experiment name -> "module:function" taking a ScenarioContext, returning a ScenarioOutcome
EXPERIMENTS: dict[str, str] = {
    "chain": "pandahrc.scenarios.chain:run_chain",
    "cbf_egg_guidance": "pandahrc.experiments.safety.egg:cbf_egg_guidance",
    "cbf_head_nullspace": "pandahrc.experiments.safety.head:cbf_head_nullspace",
    "contact_peg_collision": "pandahrc.experiments.contact.scenarios:peg_collision",
    "contact_peg_cooperation": "pandahrc.experiments.contact.scenarios:peg_cooperation",
    "contact_coop_during_collision": "pandahrc.experiments.contact.scenarios:coop_during_collision",
    "mpvi_double_integrator": "pandahrc.experiments.mpvi.double_integrator:double_integrator",
    "mpvi_free_motion": "pandahrc.experiments.mpvi.free_motion:free_motion",
    "mpvi_guidance": "pandahrc.experiments.mpvi.guidance:guidance",
    "mpvi_force_prediction": "pandahrc.experiments.mpvi.force_prediction:force_prediction",
    "mpvi_assembly_camera": "pandahrc.experiments.mpvi.assembly_camera:assembly_camera",
    "stiction_nullspace_drift": "pandahrc.experiments.stiction.trajectories:stiction_nullspace_drift",
    "stiction_cl_ol": "pandahrc.experiments.stiction.trajectories:stiction_cl_ol",
    "stiction_static_joint": "pandahrc.experiments.stiction.trajectories:stiction_static_joint",
    "stiction_friction_dispersion": "pandahrc.experiments.stiction.guidance:stiction_friction_dispersion",
    "stiction_guidance_effort": "pandahrc.experiments.stiction.guidance:stiction_guidance_effort",
    "teach_session": "pandahrc.experiments.teach.session:run_teach_session",
}

#: metrics name -> "module:function" taking (spec, probe, hardware node), returning a dict
METRICS: dict[str, str] = {
    "impedance_push": "pandahrc.scenarios.metrics:impedance_push",
}

MetricsFunction = Callable[[dict[str, Any], Any, Any], dict[str, Any]]


def _registered(what: str, table: dict[str, str], name: Any) -> str:
    """The target of ``name`` in ``table``, or a one-line refusal listing the valid names."""
    if not isinstance(name, str) or name not in table:
        raise ScenarioError(f"unknown scenario {what} {name!r}; valid: {', '.join(sorted(table))}")
    return table[name]


def check_names(spec: dict[str, Any]) -> None:
    """Refuse a spec whose ``kind`` or ``metrics`` is not a registered name (nothing is imported)."""
    _registered("kind", EXPERIMENTS, spec.get("kind", "chain"))
    if spec.get("metrics") is not None:
        _registered("metrics", METRICS, spec["metrics"])


def _load(target: str) -> Any:
    module, function = target.split(":")
    return getattr(importlib.import_module(module), function)


def experiment(name: Any) -> ScenarioFunction:
    """The registered experiment ``name``."""
    return _load(_registered("kind", EXPERIMENTS, name))  # type: ignore[no-any-return]


def metrics_function(name: Any) -> MetricsFunction:
    """The registered metrics function ``name``."""
    return _load(_registered("metrics", METRICS, name))  # type: ignore[no-any-return]
