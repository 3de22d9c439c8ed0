"""``pandahrc service list [-t] | call SERVICE TYPE [VALUES]``, as ``ros2 service`` does.

``call`` builds the request from a YAML mapping (``'{data: true}'``; empty: the defaults), sends it
and prints the response as YAML; e.g. the hardware node's error recovery after a reflex:
``pandahrc service call /hardware/error_recovery std_srvs/srv/Trigger``. The type, the YAML and
every field are checked before any DDS traffic; a bad one, a service that does not appear and a
call that is not answered are each one line on stderr with exit code 2.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import rclpy
import yaml

from pandahrc.cli.argument_types import positive_float
from pandahrc.cli.errors import CliError
from pandahrc.cli.ros_context import cli_node, spin_for
from pandahrc.ros.message_fields import FieldError, fill_message, interface_class, message_to_plain
from pandahrc.ros.topics import is_hidden
from pandahrc.ros.yaml_values import load_yaml


def parse_values(text: str) -> Any:
    """The YAML of a request or message (``''``: ``None``, the defaults)."""
    try:
        return load_yaml(text) if text.strip() else None
    except yaml.YAMLError as exc:
        problem = getattr(exc, "problem", None) or type(exc).__name__
        raise CliError(f"values are not YAML ({problem}): {text!r}") from None


def build(type_name: str, kind: str, text: str, allow_nonfinite: bool) -> Any:
    """The request (``kind='srv'``: ``(class, request)``) or message (``'msg'``) for ``text``."""
    try:
        cls = interface_class(type_name, kind)
        values = parse_values(text)
        target = cls.Request() if kind == "srv" else cls()
        return cls, fill_message(target, values, allow_nonfinite=allow_nonfinite)
    except FieldError as exc:
        raise CliError(str(exc)) from None


def spin_until_done(node: Any, future: Any, timeout: float, what: str) -> Any:
    end = time.monotonic() + timeout
    while not future.done():
        if time.monotonic() > end:
            raise CliError(f"no answer from {what} within {timeout:g} s")
        rclpy.spin_once(node, timeout_sec=0.05)
    return future.result()


def settle(node: Any, seconds: float = 0.5) -> None:
    """The server sees the request topic before its reply writer has matched this client's reader:
    a request sent at once can be answered into the void, so let discovery finish first."""
    spin_for(node, seconds)


def cmd_call(args: argparse.Namespace) -> int:
    cls, request = build(args.type, "srv", args.values, args.allow_nonfinite)
    with cli_node() as node:
        try:
            name = node.resolve_service_name(args.service)
        except RuntimeError as exc:
            raise CliError(f"not a service name: {args.service!r} ({' '.join(str(exc).split())})") from None
        wanted = f"{cls.__module__.split('.')[0]}/srv/{cls.__name__}"
        end = time.monotonic() + args.timeout
        offered: list[str] = []
        while not offered and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
            if node.count_services(name):
                offered = dict(node.get_service_names_and_types()).get(name, [])
        if not offered:
            raise CliError(f"service {name} not found within {args.timeout:g} s")
        if wanted not in offered:
            raise CliError(f"service {name} is of type {', '.join(offered)}, not {wanted}")
        # the client after the type check: the graph lists clients' types under the name too
        client = node.create_client(cls, name)
        if not client.wait_for_service(timeout_sec=max(end - time.monotonic(), 0.1)):
            raise CliError(f"service {name} did not answer its discovery within {args.timeout:g} s")
        settle(node)
        response = spin_until_done(node, client.call_async(request), args.timeout, args.service)
    print(yaml.safe_dump(message_to_plain(response), default_flow_style=False, sort_keys=False).strip())
    return 0


def cmd_list(args: argparse.Namespace) -> int:
    with cli_node() as node:
        settle(node, args.wait)
        for name, types in sorted(node.get_service_names_and_types()):
            if is_hidden(name) and not args.include_hidden_services:
                continue
            print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("service", help="list / call services of the running graph")
    sub = p.add_subparsers(dest="service_cmd", required=True)
    sp = sub.add_parser("list")
    sp.add_argument("-t", "--show-types", action="store_true")
    sp.add_argument("--wait", type=positive_float, default=2.0, help="discovery time [s]")
    sp.add_argument("--include-hidden-services", action="store_true", help="also names with a '_' token")
    sp.set_defaults(func=cmd_list)
    sp = sub.add_parser("call")
    sp.add_argument("service", help="e.g. /hardware/error_recovery")
    sp.add_argument("type", help="e.g. std_srvs/srv/Trigger")
    sp.add_argument("values", nargs="?", default="", help="the request as YAML, e.g. '{data: true}'")
    sp.add_argument(
        "--timeout", type=positive_float, default=10.0, help="wait for the service, then its answer [s]"
    )
    sp.add_argument("--allow-nonfinite", action="store_true", help="send NaN / inf in float fields")
    sp.set_defaults(func=cmd_call)
