"""Every parameter of every node is bounded, and the values that harmed a node are refused.

The bounds live in each node's :class:`ParameterSpec` checks, run by ``declare_parameters``;
the harmful values are set on real nodes (start-up and run time) and must be refused with a
reason that names the bound, leaving the node as it was.
"""

from __future__ import annotations

import importlib
import math
from typing import Any

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

from pandahrc.model.limits import PANDA_LIMITS
from pandahrc.nodes.registry import NODE_TYPES, node_class
from pandahrc.ros.parameters import ParameterSpec, declare_parameters, finite_in

HUGE = 1e12


def _specs(node_type: str) -> tuple[ParameterSpec, ...]:
    return importlib.import_module(NODE_TYPES[node_type].split(":")[0]).PARAMETERS


def _huge_values(spec: ParameterSpec) -> list[Any]:
    """Values of the spec's kind that no parameter may take: beyond any bound, of any length."""
    d = spec.default
    if isinstance(d, int):
        return [10**12, -(10**12)]
    if isinstance(d, float):
        return [HUGE, -HUGE]
    if isinstance(d, str):
        return ["x" * 2_000_000]
    if d and isinstance(d[0], str):
        return [[f"n{i}" for i in range(100_000)]]
    lengths = sorted({len(d), 1, 2, 3, 4, 6, 7, 8, 12} - {0})
    return [[s * HUGE] * n for n in lengths for s in (1.0, -1.0)] + [[0.0] * 100_000]


@pytest.mark.parametrize("node_type", sorted(NODE_TYPES))
def test_every_parameter_of_every_node_is_bounded(node_type):
    for spec in _specs(node_type):
        if isinstance(spec.default, bool):
            continue  # bounded by its type
        assert spec.check is not None, f"{node_type}.{spec.name} has no check"
        assert spec.check(spec.default) is None, f"{node_type}.{spec.name}: default refused"
        for value in _huge_values(spec):
            assert spec.check(value), f"{node_type}.{spec.name} accepts {str(value)[:40]}"


def test_a_spec_without_bounds_is_refused_when_declared(ros):
    node = Node("unbounded_node")
    try:
        with pytest.raises(TypeError, match="'gain' has no check"):
            declare_parameters(node, [ParameterSpec("gain", 1.0, "a gain")])
        declare_parameters(
            node, [ParameterSpec("flag", True, "a bool"), ParameterSpec("k", 1.0, "k", finite_in(0, 2))]
        )
    finally:
        node.destroy_node()


#: (node type, parameter, harmful value, words of the reason)
HARMFUL = [
    ("contact_classifier", "N", 100_000, "must be an integer <= 2000 (the sliding DFT allocates"),
    ("contact_classifier", "N", 20_000, "<= 2000"),
    ("cartesian_impedance_controller", "q_nullspace", [HUGE] * 7, "outside the joint limits"),
    (
        "cartesian_impedance_controller",
        "q_nullspace",
        [0.0, 0.0, 0.0, 0.5, 0.0, 1.5, 0.0],
        "panda_joint4 = 0.5",
    ),
    ("mpvi_controller", "translational_stiffness", HUGE, "must be in [-5000.0, 5000.0]"),
    ("mpvi_controller", "step", HUGE, "must be in [-1.0, 1.0]"),
    ("mpvi_controller", "gamma", HUGE, "must be in [-10000.0, 10000.0]"),
    ("mpvi_controller", "horizon", 100_000, "<= 200"),
    ("mpvi_controller", "obstacles", [0.0, 0.0, 0.0, 0.1] * 65, "at most 64 obstacles"),
    ("cbf_safety_filter", "stiffness", [HUGE] * 6, "values must be in [0.0, 5000.0]"),
    ("cbf_safety_filter", "damping", [HUGE] * 6, "values must be in [0.0, 1000.0]"),
    ("cbf_safety_filter", "fallback_joint_damping", [HUGE] * 7, "values must be in [0.0, 200.0]"),
    ("cbf_safety_filter", "q_desired", [HUGE] * 7, "outside the joint limits"),
    ("hardware_node", "torque_thresholds_upper", [0.0] * 7, "values must be in [5.0, 1000.0]"),
    ("hardware_node", "force_thresholds_upper", [0.0] * 6, "values must be in [5.0, 1000.0]"),
    ("stiction_nullspace_controller", "goal", [HUGE] * 7, "outside the joint limits"),
]


@pytest.fixture(scope="module")
def nodes():
    import rclpy

    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    made: dict[str, Any] = {}

    def get(node_type: str) -> Any:
        if node_type not in made:
            made[node_type] = node_class(node_type)(context=context, use_global_arguments=False)
        return made[node_type]

    yield get
    for n in made.values():
        n.destroy_node()
    rclpy.try_shutdown(context=context)


def _value(v: Any) -> Any:
    return list(v) if hasattr(v, "__len__") and not isinstance(v, str) else v


@pytest.mark.parametrize(("node_type", "name", "value", "reason"), HARMFUL)
def test_harmful_values_are_refused_at_run_time_with_a_reason(nodes, node_type, name, value, reason):
    node = nodes(node_type)
    before = _value(node.get_parameter(name).value)
    [result] = node.set_parameters([Parameter(name, value=value)])
    assert not result.successful
    assert result.reason.startswith(name) and reason in result.reason, result.reason
    assert _value(node.get_parameter(name).value) == before


@pytest.mark.parametrize(
    ("node_type", "name", "value", "reason"),
    [h for h in HARMFUL if h[1] in ("N", "q_nullspace", "torque_thresholds_upper")],
)
def test_harmful_values_are_refused_at_start_up_with_a_reason(ros, node_type, name, value, reason):
    with pytest.raises(ValueError) as exc:
        node_class(node_type)(parameter_overrides=[Parameter(name, value=value)], use_global_arguments=False)
    assert f"parameter {name!r}" in str(exc.value) and reason in str(exc.value)


def test_every_joint_limit_bounds_the_posture_targets():
    from pandahrc.ros.parameters import joint_positions

    check = joint_positions(allow_empty=True)
    inside = list(0.5 * (PANDA_LIMITS.q_min + PANDA_LIMITS.q_max))
    assert check(inside) is None and check([]) is None
    for j in range(7):
        for bound, step in ((PANDA_LIMITS.q_min[j], -1e-3), (PANDA_LIMITS.q_max[j], 1e-3)):
            q = list(inside)
            q[j] = float(bound)
            assert check(q) is None  # the limit itself is reachable
            q[j] = float(bound) + step
            assert f"panda_joint{j + 1} = " in (check(q) or "")
    assert "non-finite" in (check([math.nan] * 7) or "")
    assert "7" in (joint_positions(allow_empty=False)([]) or "")


@pytest.mark.parametrize("node_type", sorted(NODE_TYPES))
def test_every_bound_is_stated_in_words_for_param_describe(node_type):
    from pandahrc.ros.parameters import constraint_of

    for spec in _specs(node_type):
        if not isinstance(spec.default, bool):
            assert constraint_of(spec.check), f"{node_type}.{spec.name}: its check states no constraint"


def test_the_stated_constraints_say_what_each_check_enforces():
    from pandahrc.ros.parameters import (
        constraint_of,
        finite_array,
        integer_in,
        joint_positions,
        names,
        one_of,
        text,
    )

    assert constraint_of(finite_in(0.0, 5.0)) == "a finite number in [0.0, 5.0]"
    assert constraint_of(integer_in(2, 2000, "allocates")) == "an integer in [2, 2000] (allocates)"
    assert constraint_of(finite_array((0, 6), 0.0, 1e3)) == "0 or 6 finite values in [0.0, 1000.0]"
    assert constraint_of(finite_array(3)) == "3 finite values"
    assert constraint_of(finite_array(range(0, 40))) == "at most 39 finite values"
    assert constraint_of(joint_positions(allow_empty=True)).startswith("[] or 7 joint angles")
    assert constraint_of(text(256)) == "a string of at most 256 characters"
    assert constraint_of(names(8)) == "at most 8 unique names of at most 256 characters"
    assert constraint_of(one_of("fast", "ordinary")) == "one of: fast, ordinary"
    assert constraint_of(lambda v: None) == ""


def test_the_descriptor_carries_the_stated_constraint(ros):
    node = Node("described_node")
    try:
        declare_parameters(node, [ParameterSpec("gain", 1.0, "a gain", finite_in(0.0, 5.0))])
        descriptor = node.describe_parameter("gain")
        assert descriptor.additional_constraints == "a finite number in [0.0, 5.0]"
        assert descriptor.description == "a gain"
    finally:
        node.destroy_node()
