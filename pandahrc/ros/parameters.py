"""Declared, described and validated ROS parameters.

A node lists its parameters as :class:`ParameterSpec` values; :func:`declare_parameters`
declares them with descriptors (description, ranges, read-only) and installs one
``on_set_parameters`` callback that runs every spec's ``check`` and refuses the whole set
with a reason when any value is invalid (NaN, wrong length, out of range...). Nothing
changes on refusal; on success the node's ``apply`` callback receives the new values.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

Check = Callable[[Any], str | None]  # returns a reason when invalid


@dataclass(frozen=True)
class ParameterSpec:
    name: str
    default: Any
    description: str
    check: Check | None = None
    read_only: bool = False
    float_range: tuple[float, float] | None = None
    int_range: tuple[int, int] | None = None


def finite_in(lo: float, hi: float) -> Check:
    def check(v: Any) -> str | None:
        if not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            return f"must be a finite number, got {v!r}"
        if not lo <= float(v) <= hi:
            return f"must be in [{lo}, {hi}], got {v}"
        return None

    return check


def finite_array(length: int | Sequence[int], lo: float = -math.inf, hi: float = math.inf) -> Check:
    lengths = (length,) if isinstance(length, int) else tuple(length)

    def check(v: Any) -> str | None:
        values = list(v)
        if len(values) not in lengths:
            return f"needs {' or '.join(map(str, lengths))} values, got {len(values)}"
        for x in values:
            if not math.isfinite(float(x)):
                return f"contains a non-finite value {x!r}"
            if not lo <= float(x) <= hi:
                return f"values must be in [{lo}, {hi}], got {x}"
        return None

    return check


def one_of(*choices: str) -> Check:
    def check(v: Any) -> str | None:
        return None if v in choices else f"must be one of {list(choices)}, got {v!r}"

    return check


def declare_parameters(
    node: Node,
    specs: Sequence[ParameterSpec],
    apply: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Declare ``specs`` on ``node``; validate every later change; returns the initial values.

    Initial values (defaults, ``--params-file`` or overrides) are validated too: an invalid
    start-up value raises ``ValueError`` with the reason, so a node never runs misconfigured.
    """
    by_name = {s.name: s for s in specs}
    values: dict[str, Any] = {}
    for spec in specs:
        desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
        if spec.float_range is not None:
            desc.floating_point_range = [
                FloatingPointRange(from_value=spec.float_range[0], to_value=spec.float_range[1], step=0.0)
            ]
        if spec.int_range is not None:
            desc.integer_range = [
                IntegerRange(from_value=spec.int_range[0], to_value=spec.int_range[1], step=0)
            ]
        default = spec.default
        if isinstance(default, (list, tuple)) and len(default) == 0:
            # empty arrays need an explicit type
            param = node.declare_parameter(spec.name, Parameter.Type.DOUBLE_ARRAY, desc)
            value = param.value if param.value is not None else []
        else:
            value = node.declare_parameter(spec.name, default, desc).value
        if spec.check is not None:
            reason = spec.check(value)
            if reason:
                raise ValueError(f"parameter {spec.name!r} {reason}")
        values[spec.name] = (
            list(value) if isinstance(value, (list, tuple)) or hasattr(value, "tolist") else value
        )

    def on_set(params: list[Parameter]) -> SetParametersResult:
        changed: dict[str, Any] = {}
        for p in params:
            spec = by_name.get(p.name)
            if spec is None:
                continue
            if spec.check is not None:
                reason = spec.check(p.value)
                if reason:
                    return SetParametersResult(successful=False, reason=f"{p.name} {reason}")
            changed[p.name] = list(p.value) if isinstance(p.value, (list, tuple)) else p.value
        if apply is not None and changed:
            try:
                apply(changed)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return values
