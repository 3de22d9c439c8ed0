"""``pandahrc node list|info``: the nodes of the running graph, as ``ros2 node`` shows them.

``list`` prints every node's full name (hidden ones, such as this tool's own, only with
``--all``); ``info NODE`` its subscribers, publishers, service servers and clients with their
types. ``topic info TOPIC`` (in :mod:`pandahrc.cli.topic`) gives one topic's type and counts.
"""

from __future__ import annotations

import argparse
from typing import Any

from pandahrc.cli.argument_types import positive_float
from pandahrc.cli.errors import CliError
from pandahrc.cli.ros_context import cli_node, spin_for
from pandahrc.ros.topics import is_hidden


def _full_name(name: str, namespace: str) -> str:
    return f"{namespace.rstrip('/')}/{name}"


def cmd_list(args: argparse.Namespace) -> int:
    with cli_node() as node:
        spin_for(node, args.wait)
        names = sorted({_full_name(n, ns) for n, ns in node.get_node_names_and_namespaces()})
    for name in names:
        if args.all or not is_hidden(name):
            print(name)
    return 0


def _section(title: str, entries: list[tuple[str, list[str]]]) -> list[str]:
    return [f"  {title}:"] + [f"    {name}: {', '.join(types)}" for name, types in sorted(entries)]


def cmd_info(args: argparse.Namespace) -> int:
    target = args.node if args.node.startswith("/") else "/" + args.node
    namespace, _, name = target.rpartition("/")
    namespace = namespace or "/"
    with cli_node() as node:
        spin_for(node, args.wait)
        known = {_full_name(n, ns) for n, ns in node.get_node_names_and_namespaces()}
        if target not in known:
            raise CliError(f"node {target!r} not found in the graph (pandahrc node list shows the nodes)")
        lines = [target]
        lines += _section("Subscribers", node.get_subscriber_names_and_types_by_node(name, namespace))
        lines += _section("Publishers", node.get_publisher_names_and_types_by_node(name, namespace))
        lines += _section("Service Servers", node.get_service_names_and_types_by_node(name, namespace))
        lines += _section("Service Clients", node.get_client_names_and_types_by_node(name, namespace))
    print("\n".join(lines))
    return 0


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("node", help="list the nodes of the running graph, or one node's endpoints")
    sub = p.add_subparsers(dest="node_cmd", required=True)
    sp = sub.add_parser("list")
    sp.add_argument("-a", "--all", action="store_true", help="also hidden nodes (a '_' name)")
    sp.add_argument("--wait", type=positive_float, default=2.0, help="discovery time [s]")
    sp.set_defaults(func=cmd_list)
    sp = sub.add_parser("info")
    sp.add_argument("node", help="node name, e.g. /hardware")
    sp.add_argument("--wait", type=positive_float, default=2.0, help="discovery time [s]")
    sp.set_defaults(func=cmd_info)
