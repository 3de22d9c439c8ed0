"""``pandahrc sim pause|resume|step [N]|speed FACTOR``: the hardware node's simulation controls.

The same services and parameter a ROS user calls (``/hardware/pause`` std_srvs/SetBool,
``/hardware/step`` std_srvs/Trigger after setting ``step_count``, parameter ``speed_factor``);
what the node refuses (anything in lockstep, a step while running, a factor outside 0.1-10) is
printed with its reason and exit code 2.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_srvs.srv import SetBool, Trigger

from pandahrc.cli.argument_types import positive_float
from pandahrc.cli.errors import CliError
from pandahrc.cli.ros_context import cli_node
from pandahrc.ros import topics


def _wait(node: Any, future: Any, timeout: float, what: str) -> Any:
    end = time.monotonic() + timeout
    while not future.done():
        if time.monotonic() > end:
            raise CliError(f"no answer from {what} within {timeout} s")
        rclpy.spin_once(node, timeout_sec=0.05)
    return future.result()


def _settle(node: Any) -> None:
    """The server sees the request topic before its reply writer has matched this client's reader:
    a request sent at once can be answered into the void, so let discovery finish first."""
    end = time.monotonic() + 0.5
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)


def _call(node: Any, kind: Any, name: str, request: Any, timeout: float) -> Any:
    client = node.create_client(kind, name)
    if not client.wait_for_service(timeout_sec=timeout):
        raise CliError(f"service {name} not found (is the hardware node running?)")
    _settle(node)
    return _wait(node, client.call_async(request), timeout, name)


def _set_parameter(node: Any, name: str, value: Any, timeout: float) -> None:
    client = AsyncParameterClient(node, "/hardware")
    if not client.wait_for_services(timeout_sec=timeout):
        raise CliError("node /hardware not found (its parameter services did not appear)")
    _settle(node)
    result = _wait(node, client.set_parameters([Parameter(name, value=value)]), timeout, "/hardware")
    if not result.results[0].successful:
        raise CliError(f"{name} refused: {result.results[0].reason}")


def cmd_sim(args: argparse.Namespace) -> int:
    if args.action == "step" and (args.value is None or args.value != int(args.value)):
        raise CliError("step takes a whole number of cycles >= 1, e.g. pandahrc sim step 10")
    if args.action == "speed" and args.value is None:
        raise CliError("speed takes a factor, e.g. pandahrc sim speed 0.5")
    if args.action in ("pause", "resume") and args.value is not None:
        raise CliError(f"{args.action} takes no value")
    with cli_node() as node:
        if args.action in ("pause", "resume"):
            response = _call(
                node, SetBool, topics.PAUSE, SetBool.Request(data=args.action == "pause"), args.timeout
            )
        elif args.action == "step":
            _set_parameter(node, "step_count", int(args.value), args.timeout)
            response = _call(node, Trigger, topics.STEP, Trigger.Request(), args.timeout)
        else:
            _set_parameter(node, "speed_factor", float(args.value), args.timeout)
            print(f"speed_factor {float(args.value):g}")
            return 0
    if not response.success:
        raise CliError(response.message)
    print(response.message)
    return 0


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("sim", help="pause / resume / step / speed of the realtime hardware node")
    p.add_argument("action", choices=("pause", "resume", "step", "speed"))
    p.add_argument("value", nargs="?", type=positive_float, help="step: cycles; speed: factor (0.1-10)")
    p.add_argument("--timeout", type=positive_float, default=10.0, help="seconds to wait for the node [s]")
    p.set_defaults(func=cmd_sim)
