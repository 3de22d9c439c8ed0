"""``pandahrc topic list|info|echo|hz|pub``.

``info TOPIC`` gives the topic's type and its publisher and subscription counts. ``echo TOPIC``
prints each message as YAML followed by ``---``, as ``ros2 topic echo`` does; ``--once`` or
``--count N`` stop after one or N messages.

``pub TOPIC TYPE VALUES`` publishes a message built from YAML, as ``ros2 topic pub`` does: once
(``--once``, after a subscriber has matched or ``--wait`` has passed), ``--times N`` at ``--rate``,
or at ``--rate`` until Ctrl-C. The type, the YAML and every field are checked before any DDS
traffic; non-finite floats are refused unless ``--allow-nonfinite``.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import rclpy
import yaml
from rclpy.qos import QoSProfile

from pandahrc.bags.qos import subscription_qos
from pandahrc.cli.argument_types import non_negative_float, non_negative_int, positive_float, positive_int
from pandahrc.cli.errors import CliError
from pandahrc.cli.ros_context import cli_node, message_class, spin_for
from pandahrc.ros.message_fields import message_to_plain
from pandahrc.ros.topics import is_hidden


def _discover(node: Any, wait: float) -> dict[str, list[str]]:
    spin_for(node, wait)
    return dict(node.get_topic_names_and_types())


def _qos_for(node: Any, topic: str) -> QoSProfile:
    """A subscription every publisher of ``topic`` matches, as ``ros2 topic echo`` chooses it:
    best-effort if any publisher is, transient-local if all are (so a latched topic such as
    ``/robot_description`` is received from a publisher that sent it long ago)."""
    return subscription_qos([i.qos_profile for i in node.get_publishers_info_by_topic(topic)], depth=100)


def _topic_type(node: Any, topic: str, wait: float) -> str:
    end = time.monotonic() + wait
    while time.monotonic() < end:
        for name, types in node.get_topic_names_and_types():
            if name == topic and types:
                return types[0]
        rclpy.spin_once(node, timeout_sec=0.05)
    raise CliError(f"topic {topic!r} not found in the graph")


def cmd_list(args: argparse.Namespace) -> int:
    with cli_node() as node:
        for name, types in sorted(_discover(node, args.wait).items()):
            if is_hidden(name) and not args.include_hidden_topics:
                continue
            print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    """``ros2 topic info``: the type and how many publishers and subscriptions the topic has."""
    with cli_node() as node:
        type_name = _topic_type(node, args.topic, args.wait)
        spin_for(node, 0.3)  # the counts of a topic just found may still be growing
        publishers = node.count_publishers(args.topic)
        subscriptions = node.count_subscribers(args.topic)
    print(f"Type: {type_name}\nPublisher count: {publishers}\nSubscription count: {subscriptions}")
    return 0


def cmd_echo(args: argparse.Namespace) -> int:
    with cli_node() as node:
        cls = message_class(_topic_type(node, args.topic, args.wait))
        count = {"n": 0}

        def cb(msg: Any) -> None:
            count["n"] += 1
            print(yaml.safe_dump(message_to_plain(msg), default_flow_style=False, sort_keys=False), end="")
            print("---", flush=True)

        node.create_subscription(cls, args.topic, cb, _qos_for(node, args.topic))
        end = time.monotonic() + args.timeout if args.timeout else None
        wanted = 1 if args.once else args.count
        while rclpy.ok() and (wanted == 0 or count["n"] < wanted):
            if end is not None and time.monotonic() > end:
                break
            rclpy.spin_once(node, timeout_sec=0.05)
    return 0


def cmd_hz(args: argparse.Namespace) -> int:
    with cli_node() as node:
        cls = message_class(_topic_type(node, args.topic, args.wait))
        stamps: list[float] = []
        node.create_subscription(
            cls, args.topic, lambda _m: stamps.append(time.monotonic()), _qos_for(node, args.topic)
        )
        end = time.monotonic() + args.window
        while rclpy.ok() and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.01)
        if len(stamps) < 2:
            raise CliError(f"fewer than 2 messages on {args.topic} in {args.window} s", code=1)
        span = stamps[-1] - stamps[0]
        rate = (len(stamps) - 1) / span if span > 0 else float("inf")
        print(f"average rate: {rate:.1f} Hz over {len(stamps)} messages ({span:.2f} s, wall clock)")
    return 0


def cmd_pub(args: argparse.Namespace) -> int:
    from rclpy.exceptions import NameValidationException

    from pandahrc.cli.service import build

    _cls, msg = build(args.type, "msg", args.values, args.allow_nonfinite)
    times = 1 if args.once else args.times
    with cli_node() as node:
        try:
            pub = node.create_publisher(type(msg), args.topic, QoSProfile(depth=10))
        except NameValidationException as exc:
            raise CliError(f"not a topic name: {args.topic!r} ({' '.join(str(exc).split())})") from None
        end = time.monotonic() + args.wait
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
        if pub.get_subscription_count():
            # matched on this side; give the subscriber's side of the match a moment too
            end = time.monotonic() + 0.3
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.05)
        sent, period, next_at = 0, 1.0 / args.rate, time.monotonic()
        while rclpy.ok() and (times is None or sent < times):
            pub.publish(msg)
            sent += 1
            if not args.quiet:
                print(f"publishing #{sent}")
            next_at += period
            while times is None or sent < times:
                remaining = next_at - time.monotonic()
                if remaining <= 0:
                    break
                rclpy.spin_once(node, timeout_sec=min(remaining, 0.05))
        # let a reliable writer deliver the last samples before the node goes away
        end = time.monotonic() + 0.2
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
    return 0


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("topic", help="list/info/echo/hz/pub topics of the running graph")
    sub = p.add_subparsers(dest="topic_cmd", required=True)
    sp = sub.add_parser("list")
    sp.add_argument("-t", "--show-types", action="store_true")
    sp.add_argument("--wait", type=positive_float, default=2.0, help="discovery time [s] (loopback: 0-3 s)")
    sp.add_argument("--include-hidden-topics", action="store_true", help="also names with a '_' token")
    sp.set_defaults(func=cmd_list)
    sp = sub.add_parser("info")
    sp.add_argument("topic")
    sp.add_argument("--wait", type=positive_float, default=3.0, help="wait for the topic [s]")
    sp.set_defaults(func=cmd_info)
    sp = sub.add_parser("echo")
    sp.add_argument("topic")
    many = sp.add_mutually_exclusive_group()
    many.add_argument("--count", type=non_negative_int, default=0, help="stop after N messages (0: never)")
    many.add_argument("--once", action="store_true", help="print one message and exit (--count 1)")
    sp.add_argument("--timeout", type=non_negative_float, default=0.0, help="stop after S seconds (0: never)")
    sp.add_argument("--wait", type=positive_float, default=3.0, help="wait for the topic [s]")
    sp.set_defaults(func=cmd_echo)
    sp = sub.add_parser("hz")
    sp.add_argument("topic")
    sp.add_argument("--window", type=positive_float, default=3.0, help="measure for S seconds")
    sp.add_argument("--wait", type=positive_float, default=3.0, help="wait for the topic [s]")
    sp.set_defaults(func=cmd_hz)
    sp = sub.add_parser("pub")
    sp.add_argument("topic")
    sp.add_argument("type", help="e.g. std_msgs/msg/Float64MultiArray")
    sp.add_argument("values", nargs="?", default="", help="the message as YAML, e.g. '{data: [1.0, 2.0]}'")
    how = sp.add_mutually_exclusive_group()
    how.add_argument("--once", action="store_true", help="publish one message and exit")
    how.add_argument("--times", type=positive_int, default=None, help="publish N messages and exit")
    sp.add_argument("--rate", type=positive_float, default=1.0, help="messages per second [Hz]")
    sp.add_argument(
        "--wait", type=non_negative_float, default=3.0, help="wait this long for a subscriber first [s]"
    )
    sp.add_argument("--allow-nonfinite", action="store_true", help="send NaN / inf in float fields")
    sp.add_argument("-q", "--quiet", action="store_true")
    sp.set_defaults(func=cmd_pub)
