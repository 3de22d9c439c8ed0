"""Running nodes: one per process (``ros2 run``-style) or several composed in one process.

Both layouts use ``rclpy.experimental.EventsExecutor`` (the C++ event-driven executor):
composed nodes exchange messages in-process through the same DDS topics, so nothing but the
latency differs between layouts. SIGINT/SIGTERM end the spin cleanly and every node's
``destroy_node`` runs (recorders close their files).
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from pandahrc.ros.environment import configure_dds_environment

NodeFactory = Callable[..., Node]


def make_executor() -> Any:
    from rclpy.experimental import EventsExecutor

    return EventsExecutor()


def spin_until_shutdown(nodes: Sequence[Node], until: Callable[[], bool] | None = None) -> None:
    """Spin ``nodes`` on one EventsExecutor until Ctrl-C/SIGTERM or ``until()`` is true."""
    executor = make_executor()
    for node in nodes:
        executor.add_node(node)
    stop = {"flag": False}

    def _sigterm(signum: int, frame: Any) -> None:
        stop["flag"] = True

    previous = signal.signal(signal.SIGTERM, _sigterm)
    try:
        while rclpy.ok() and not stop["flag"] and not (until is not None and until()):
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()


def run_single(factory: NodeFactory, args: Sequence[str] | None = None) -> None:
    """Console-script entry: ``<node> [--ros-args ...]``."""
    configure_dds_environment()
    argv = list(sys.argv if args is None else args)
    rclpy.init(args=argv)
    try:
        node = factory()
    except ValueError as exc:  # invalid start-up parameter
        print(f"error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        raise SystemExit(2) from None
    try:
        spin_until_shutdown([node])
    finally:
        rclpy.try_shutdown()
