"""A short-lived rclpy context and helper node for CLI verbs that talk to a running graph."""

from __future__ import annotations

import contextlib
import importlib
import os
import time
from collections.abc import Iterator
from typing import Any

import rclpy
from rclpy.node import Node

from pandahrc.cli.errors import CliError
from pandahrc.ros.environment import configure_dds_environment


@contextlib.contextmanager
def cli_node(name: str = "_pandahrc_cli") -> Iterator[Node]:
    """A node of this short-lived tool, joined over UDP only: a shared-memory participant joining
    can hold a running realtime chain's writes for a third of a second
    (:mod:`pandahrc.ros.environment`). Its name is hidden (``_``), as ros2cli's own node is, so
    the graph it lists does not show the tool itself."""
    configure_dds_environment(shared_memory=False)
    rclpy.init(args=[])
    node = rclpy.create_node(f"{name}_{os.getpid()}")
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def spin_for(node: Node, seconds: float) -> None:
    """Let discovery run for ``seconds`` (the graph of another process appears in 0-3 s on
    loopback)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)


def message_class(type_name: str) -> Any:
    """``'pkg/msg/Type'`` or ``'pkg/Type'`` -> the generated class."""
    parts = type_name.split("/")
    if len(parts) not in (2, 3):
        raise CliError(f"not a message type: {type_name!r}")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.msg"), parts[-1])
    except (ImportError, AttributeError):
        raise CliError(f"unknown message type {type_name!r} (is its package installed?)") from None
