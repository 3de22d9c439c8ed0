"""Declared, described and validated ROS parameters.

A node lists its parameters as :class:`ParameterSpec` values; :func:`declare_parameters`
declares them with descriptors (description, ranges, read-only) and installs one
``on_set_parameters`` callback that runs every spec's ``check`` and refuses the whole set
with a reason when any value is invalid (NaN, wrong length, out of range...). Nothing
changes on refusal; on success the node's ``apply`` callback receives the new values.

Every parameter is bounded here: a spec without a ``check`` (a bool excepted) is refused when
the node declares it, and the checks bound magnitudes (``finite_in``), sizes that allocate
(``integer_in``, array lengths), texts (``text``) and targets that move the robot
(``joint_positions``); a model's own ``validate`` may then refine the values further.

Values are read as ROS users type them (:func:`as_declared`): an integer for a double
parameter (``-p translational_stiffness:=400``, ``--set ...=400``, a launch or params file,
``param set``) is that double, integers in a double array are doubles, and an empty list
(which rclpy types as a byte array) is the declared array type, empty. The same coercion runs
on the start-up values and on every later set, so the type of a parameter never depends on
how its value was written.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

Check = Callable[[Any], str | None]  # returns a reason when invalid


def stated(check: Check, constraint: str) -> Check:
    """``check`` with the constraint it enforces in words (``check.constraint``), which the
    parameter's descriptor carries as ``additional_constraints`` (``param describe`` prints it)."""
    check.constraint = constraint  # type: ignore[attr-defined]
    return check


def constraint_of(check: Check | None) -> str:
    """The words :func:`stated` gave a check ('' for a check without them)."""
    return str(getattr(check, "constraint", ""))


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
    """A number in ``[lo, hi]`` (an integer counts: ``-p k:=400`` for a double)."""

    def check(v: Any) -> str | None:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            return f"must be a finite number, got {v!r}"
        if not lo <= float(v) <= hi:
            return f"must be in [{lo}, {hi}], got {v}"
        return None

    return stated(check, f"a finite number in [{lo}, {hi}]")


def integer_in(lo: int, hi: int, why: str = "") -> Check:
    """An integer in ``[lo, hi]`` (sizes that allocate, counts, seeds); ``why`` explains ``hi``."""

    def check(v: Any) -> str | None:
        if isinstance(v, bool) or not isinstance(v, int):
            return f"must be an integer, got {v!r}"
        if v < lo:
            return f"must be an integer >= {lo}, got {v}"
        if v > hi:
            return f"must be an integer <= {hi}{f' ({why})' if why else ''}, got {v}"
        return None

    return stated(check, f"an integer in [{lo}, {hi}]" + (f" ({why})" if why else ""))


def finite_array(length: int | Sequence[int], lo: float = -math.inf, hi: float = math.inf) -> Check:
    """An array of one of the ``length`` s whose values are finite and in ``[lo, hi]``."""
    lengths = (length,) if isinstance(length, int) else tuple(length)

    def check(v: Any) -> str | None:
        values = list(v)
        if len(values) not in lengths:
            if len(lengths) > 8:
                return f"needs at most {max(lengths)} values, got {len(values)}"
            return f"needs {' or '.join(map(str, lengths))} values, got {len(values)}"
        for x in values:
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(float(x)):
                return f"contains a non-finite value {x!r}"
            if not lo <= float(x) <= hi:
                return f"values must be in [{lo}, {hi}], got {x}"
        return None

    count = f"at most {max(lengths)}" if len(lengths) > 8 else " or ".join(map(str, lengths))
    bounds = f" in [{lo}, {hi}]" if math.isfinite(lo) or math.isfinite(hi) else ""
    return stated(check, f"{count} finite values{bounds}")


def joint_positions(*, allow_empty: bool) -> Check:
    """Seven joint angles inside the Panda's position limits (``[]`` too when ``allow_empty``).

    A posture target outside ``[q_min, q_max]`` would pull the arm into its limits (the null-space
    spring of Paper V Eq. 15, a goal of Paper I), so it is refused before it can move the robot.
    """
    from pandahrc.model.limits import JOINT_NAMES, PANDA_LIMITS

    shape = finite_array((0, 7) if allow_empty else 7)

    def check(v: Any) -> str | None:
        reason = shape(v)
        if reason:
            return reason
        for name, x, q_lo, q_hi in zip(JOINT_NAMES, v, PANDA_LIMITS.q_min, PANDA_LIMITS.q_max, strict=False):
            if not q_lo <= float(x) <= q_hi:
                return f"{name} = {x} rad is outside the joint limits [{q_lo}, {q_hi}]"
        return None

    return stated(check, f"{'[] or ' if allow_empty else ''}7 joint angles inside the Panda's limits [rad]")


def text(max_chars: int = 1_000_000) -> Check:
    """A string of at most ``max_chars`` characters (file paths, topic names, YAML text)."""

    def check(v: Any) -> str | None:
        if not isinstance(v, str):
            return f"must be a string, got {v!r}"
        return None if len(v) <= max_chars else f"must be at most {max_chars} characters, got {len(v)}"

    return stated(check, f"a string of at most {max_chars} characters")


def names(max_count: int, max_chars: int = 256) -> Check:
    """An array of at most ``max_count`` unique strings."""

    def check(v: Any) -> str | None:
        items = [str(n) for n in v]
        if len(items) > max_count:
            return f"needs at most {max_count} names, got {len(items)}"
        if any(len(n) > max_chars for n in items):
            return f"names must be at most {max_chars} characters"
        return None if len(set(items)) == len(items) else f"names must be unique, got {items}"

    return stated(check, f"at most {max_count} unique names of at most {max_chars} characters")


def one_of(*choices: str) -> Check:
    def check(v: Any) -> str | None:
        return None if v in choices else f"must be one of {list(choices)}, got {v!r}"

    return stated(check, f"one of: {', '.join(choices)}")


_ARRAY_TYPES = frozenset(
    {
        Parameter.Type.BYTE_ARRAY,
        Parameter.Type.BOOL_ARRAY,
        Parameter.Type.INTEGER_ARRAY,
        Parameter.Type.DOUBLE_ARRAY,
        Parameter.Type.STRING_ARRAY,
    }
)


def declared_type(default: Any) -> Parameter.Type:
    """The ROS type a spec's default declares (an empty list: a double array)."""
    if isinstance(default, (list, tuple)) and len(default) == 0:
        return Parameter.Type.DOUBLE_ARRAY
    return Parameter.Type.from_parameter_value(default)


def type_name(kind: Parameter.Type) -> str:
    """``DOUBLE_ARRAY`` -> ``double array`` (for refusals)."""
    return kind.name.lower().replace("_", " ")


def as_declared(param: Parameter, declared: Parameter.Type) -> Parameter:
    """``param`` as a value of type ``declared`` when a ROS user means that; else unchanged.

    An integer for a double, an integer array for a double array and an empty array of any
    type for any array type convert; every other mismatch is left for the type check to refuse.
    """
    kind = param.type_
    if kind == declared or kind == Parameter.Type.NOT_SET:
        return param
    value = param.value
    if declared == Parameter.Type.DOUBLE and kind == Parameter.Type.INTEGER:
        return Parameter(param.name, Parameter.Type.DOUBLE, float(value))
    if declared in _ARRAY_TYPES and kind in _ARRAY_TYPES and len(value) == 0:
        return Parameter(param.name, declared, [])
    if declared == Parameter.Type.DOUBLE_ARRAY and kind == Parameter.Type.INTEGER_ARRAY:
        return Parameter(param.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in value])
    return param


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, (list, tuple)) or hasattr(value, "tolist") else value


def declare_parameters(
    node: Node,
    specs: Sequence[ParameterSpec],
    apply: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Declare ``specs`` on ``node``; validate every later change; returns the initial values.

    Initial values (defaults, ``--params-file``, ``-p`` or overrides) are coerced by
    :func:`as_declared` and validated too: a value of the wrong type or an invalid start-up
    value raises ``ValueError`` with the reason, so a node never runs misconfigured.
    """
    for spec in specs:  # every value a user can give is bounded; a bool is bounded by its type
        if spec.check is None and not isinstance(spec.default, bool):
            raise TypeError(f"{node.get_name()}: parameter {spec.name!r} has no check (bounds)")
    by_name = {s.name: s for s in specs}
    types = {s.name: declared_type(s.default) for s in specs}
    # rclpy reads -p / --params-file / parameter_overrides into this table before declaring;
    # coercing there is the one way to let `-p stiffness:=400` declare a double
    overrides: dict[str, Parameter] = getattr(node, "_parameter_overrides", {})
    values: dict[str, Any] = {}
    for spec in specs:
        kind = types[spec.name]
        if spec.name in overrides:
            given = as_declared(overrides[spec.name], kind)
            if given.type_ == Parameter.Type.NOT_SET and kind in _ARRAY_TYPES:
                given = Parameter(spec.name, kind, [])  # rcl reads `-p name:=[]` as no value
            if given.type_ != kind:
                raise ValueError(
                    f"{node.get_name()}: parameter {spec.name!r} must be a {type_name(kind)}, "
                    f"got {given.value!r} ({type_name(given.type_)})"
                )
            if given.type_ in _ARRAY_TYPES and len(given.value) == 0:
                # rclpy retypes an empty override as a byte array when declaring: declare
                # without it, the empty array is set below
                del overrides[spec.name]
                empty_given = True
            else:
                overrides[spec.name] = given
                empty_given = False
        else:
            empty_given = False
        desc = ParameterDescriptor(
            description=spec.description,
            read_only=spec.read_only,
            additional_constraints=constraint_of(spec.check),
        )
        if spec.float_range is not None:
            desc.floating_point_range = [
                FloatingPointRange(from_value=spec.float_range[0], to_value=spec.float_range[1], step=0.0)
            ]
        if spec.int_range is not None:
            desc.integer_range = [
                IntegerRange(from_value=spec.int_range[0], to_value=spec.int_range[1], step=0)
            ]
        try:
            if isinstance(spec.default, (list, tuple)) and len(spec.default) == 0:
                param = node.declare_parameter(spec.name, kind, desc)  # an empty array needs its type
                value = param.value
                if value is None:  # declared with no value: hold the typed empty array
                    node.set_parameters([Parameter(spec.name, kind, [])])
                    value = []
            else:
                value = node.declare_parameter(spec.name, spec.default, desc).value
            if empty_given and len(value) > 0:
                node.set_parameters([Parameter(spec.name, kind, [])])
                value = []
        except ParameterException as exc:
            raise ValueError(f"{node.get_name()}: parameter {spec.name!r}: {exc}") from None
        if spec.check is not None:
            reason = spec.check(value)
            if reason:
                raise ValueError(f"{node.get_name()}: parameter {spec.name!r} {reason}")
        values[spec.name] = _plain(value)

    def coerce(params: list[Parameter]) -> list[Parameter]:
        return [as_declared(p, types[p.name]) if p.name in types else p for p in params]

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
            changed[p.name] = _plain(p.value)
        if apply is not None and changed:
            try:
                apply(changed)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    node.add_pre_set_parameters_callback(coerce)
    node.add_on_set_parameters_callback(on_set)
    return values
