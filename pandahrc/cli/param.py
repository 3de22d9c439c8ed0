"""``pandahrc param list|get|set|describe|dump NODE ...`` through the standard parameter services.

``describe NODE NAME`` prints a parameter's type, description and constraints (its range, read
only) as ``ros2 param describe`` does; ``dump NODE`` prints every parameter as a params file
(``NODE: {ros__parameters: ...}``) that ``--ros-args --params-file`` and launch files load;
``load NODE FILE`` sets a running node's parameters from such a file (its entry for the node, or
``/**``), each as ``param set`` would; a read-only parameter is left as it is and said so.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import rclpy
import yaml
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient

from pandahrc.cli.argument_types import positive_float
from pandahrc.cli.errors import CliError
from pandahrc.cli.ros_context import cli_node
from pandahrc.ros.parameters import as_declared
from pandahrc.ros.yaml_values import load_yaml


def _wait(node: Any, future: Any, timeout: float) -> Any:
    end = time.monotonic() + timeout
    while not future.done():
        if time.monotonic() > end:
            raise CliError("no answer from the parameter service (timeout)")
        rclpy.spin_once(node, timeout_sec=0.05)
    return future.result()


def _client(node: Any, target: str, timeout: float) -> AsyncParameterClient:
    client = AsyncParameterClient(node, target.lstrip("/") if not target.startswith("/") else target)
    if not client.wait_for_services(timeout_sec=timeout):
        raise CliError(f"node {target!r} not found (its parameter services did not appear in {timeout} s)")
    return client


def _value(pv: Any) -> Any:
    return parameter_value_to_python(pv)


def cmd_list(args: argparse.Namespace) -> int:
    with cli_node() as node:
        client = _client(node, args.node, args.timeout)
        result = _wait(node, client.list_parameters([], 0), args.timeout)
        for name in sorted(result.result.names):
            print(name)
    return 0


def cmd_get(args: argparse.Namespace) -> int:
    with cli_node() as node:
        client = _client(node, args.node, args.timeout)
        result = _wait(node, client.get_parameters([args.name]), args.timeout)
        values = result.values
        if not values or values[0].type == 0:
            raise CliError(f"parameter {args.name!r} not set on {args.node}")
        value = _plain(_value(values[0]))
        print(yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip())
    return 0


def _parameter(name: str, value: Any, declared: int | None) -> Parameter:
    """The ``Parameter`` a typed value means, as the node declared it (``1`` for a double is 1.0)."""
    numbers = isinstance(value, list) and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
    )
    if numbers and any(isinstance(v, float) for v in value):
        value = [float(v) for v in value]  # YAML [.nan, 1] mixes floats and ints
    try:
        param = Parameter(name, value=value)
    except (TypeError, ValueError):
        raise CliError(
            f"{name}: {value!r} is not a parameter value (a bool, number, string or a list of one kind)"
        ) from None
    if declared is None or declared == ParameterType.PARAMETER_NOT_SET:
        return param
    return as_declared(param, Parameter.Type(declared))


def cmd_set(args: argparse.Namespace) -> int:
    try:
        value = load_yaml(args.value)
    except yaml.YAMLError:
        value = args.value
    with cli_node() as node:
        client = _client(node, args.node, args.timeout)
        types = _wait(node, client.get_parameter_types([args.name]), args.timeout).types
        param = _parameter(args.name, value, types[0] if types else None)
        result = _wait(node, client.set_parameters([param]), args.timeout)
        r = result.results[0]
        if not r.successful:
            raise CliError(f"setting {args.name} refused: {r.reason}")
        print("Set parameter successful")
    return 0


#: ``rcl_interfaces/msg/ParameterType`` -> the word ``ros2 param describe`` prints
TYPE_NAMES = {
    ParameterType.PARAMETER_BOOL: "boolean",
    ParameterType.PARAMETER_INTEGER: "integer",
    ParameterType.PARAMETER_DOUBLE: "double",
    ParameterType.PARAMETER_STRING: "string",
    ParameterType.PARAMETER_BYTE_ARRAY: "byte array",
    ParameterType.PARAMETER_BOOL_ARRAY: "boolean array",
    ParameterType.PARAMETER_INTEGER_ARRAY: "integer array",
    ParameterType.PARAMETER_DOUBLE_ARRAY: "double array",
    ParameterType.PARAMETER_STRING_ARRAY: "string array",
}


def describe_lines(descriptor: Any) -> list[str]:
    """A ``ParameterDescriptor`` as ``ros2 param describe`` prints it."""
    lines = [
        f"Parameter name: {descriptor.name}",
        f"  Type: {TYPE_NAMES.get(descriptor.type, 'not set')}",
    ]
    if descriptor.description:
        lines.append(f"  Description: {descriptor.description}")
    lines.append("  Constraints:")
    if descriptor.read_only:
        lines.append("    Read only: true")
    for ranges in (descriptor.floating_point_range, descriptor.integer_range):
        for r in ranges:
            lines += [f"    Min value: {r.from_value}", f"    Max value: {r.to_value}"]
            if r.step:
                lines.append(f"    Step: {r.step}")
    if descriptor.additional_constraints:
        lines.append(f"    Additional constraints: {descriptor.additional_constraints}")
    return lines


def cmd_describe(args: argparse.Namespace) -> int:
    with cli_node() as node:
        client = _client(node, args.node, args.timeout)
        result = _wait(node, client.describe_parameters([args.name]), args.timeout)
        descriptors = [d for d in result.descriptors if d.type != ParameterType.PARAMETER_NOT_SET]
        if not descriptors:
            raise CliError(f"parameter {args.name!r} not declared on {args.node}")
        print("\n".join(describe_lines(descriptors[0])))
    return 0


def _plain(value: Any) -> Any:
    return list(value) if hasattr(value, "tolist") or isinstance(value, tuple) else value


def cmd_dump(args: argparse.Namespace) -> int:
    with cli_node() as node:
        client = _client(node, args.node, args.timeout)
        names = sorted(_wait(node, client.list_parameters([], 0), args.timeout).result.names)
        values = _wait(node, client.get_parameters(names), args.timeout).values if names else []
    parameters = {name: _plain(_value(pv)) for name, pv in zip(names, values, strict=True) if pv.type != 0}
    node_name = args.node if args.node.startswith("/") else "/" + args.node
    print(yaml.safe_dump({node_name: {"ros__parameters": parameters}}, sort_keys=False), end="")
    return 0


def _flatten(values: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{a: {b: 1}}`` -> ``{'a.b': 1}`` (a params file nests a parameter's dotted name)."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


def file_parameters(path: str, node_name: str) -> dict[str, Any]:
    """The parameters a params file gives ``node_name`` (``/name``): its own entry over ``/**``."""
    try:
        with open(path, encoding="utf-8") as f:
            data = load_yaml(f)
    except OSError as exc:
        raise CliError(f"cannot read {path}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise CliError(f"{path} is not YAML: {str(exc).splitlines()[0]}") from None
    if not isinstance(data, dict):
        raise CliError(f"{path}: a params file maps node names to {{ros__parameters: ...}}")
    found: dict[str, Any] = {}
    for key in ("/**", node_name.lstrip("/"), node_name):
        entry = data.get(key)
        if entry is None:
            continue
        if not isinstance(entry, dict) or not isinstance(entry.get("ros__parameters"), dict):
            raise CliError(f"{path}: the entry {key!r} has no ros__parameters mapping")
        found.update(_flatten(entry["ros__parameters"]))
    if not found:
        raise CliError(f"{path} has no parameters for {node_name} (nor for /**)")
    return found


def cmd_load(args: argparse.Namespace) -> int:
    node_name = args.node if args.node.startswith("/") else "/" + args.node
    wanted = file_parameters(args.file, node_name)
    refused: list[str] = []
    with cli_node() as node:
        client = _client(node, args.node, args.timeout)
        declared = set(_wait(node, client.list_parameters([], 0), args.timeout).result.names)
        refused += [f"{name}: not declared on {node_name}" for name in wanted if name not in declared]
        names = [name for name in wanted if name in declared]
        described = _wait(node, client.describe_parameters(names), args.timeout).descriptors if names else []
        for name, descriptor in zip(names, described, strict=True):
            if descriptor.read_only:
                print(f"{name}: read only, left as it is")
                continue
            param = _parameter(name, wanted[name], descriptor.type)
            result = _wait(node, client.set_parameters([param]), args.timeout).results[0]
            if result.successful:
                print(f"Set parameter {name} successful")
            else:
                refused.append(f"{name}: {result.reason}")
    if refused:
        raise CliError(f"{len(refused)} of {len(wanted)} parameters refused: " + "; ".join(refused))
    return 0


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("param", help="list/get/set/describe/dump/load parameters of a running node")
    sub = p.add_subparsers(dest="param_cmd", required=True)
    for name, fn, extra in (
        ("list", cmd_list, ()),
        ("get", cmd_get, ("name",)),
        ("set", cmd_set, ("name", "value")),
        ("describe", cmd_describe, ("name",)),
        ("dump", cmd_dump, ()),
        ("load", cmd_load, ("file",)),
    ):
        sp = sub.add_parser(name)
        sp.add_argument("node", help="node name, e.g. /cartesian_impedance_controller")
        for e in extra:
            sp.add_argument(e)
        sp.add_argument("--timeout", type=positive_float, default=5.0, help="wait for the node [s]")
        sp.set_defaults(func=fn)
