"""Shared test set-up: DDS stays on loopback, in a domain of this run's own; the ideal sensing profile."""

from __future__ import annotations

import contextlib
import os
import signal
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from pandahrc.ros.environment import configure_dds_environment

configure_dds_environment()  # before any rclpy.init: the loopback profile, as every entry point
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
# regression checks run the ideal plant; tests of the sensing defaults unset this themselves
os.environ["PANDAHRC_SENSING"] = "ideal"


def _descendants(pid: int) -> list[int]:
    """Every process below ``pid`` (children first found through ``/proc``)."""
    out: list[int] = []
    todo = [pid]
    while todo:
        parent = todo.pop()
        for task in Path(f"/proc/{parent}/task").glob("*/children"):
            with contextlib.suppress(OSError):
                kids = [int(c) for c in task.read_text().split()]
                out += kids
                todo += kids
    return out


@pytest.fixture(autouse=True)
def _no_pandahrc_process_outlives_its_test() -> Iterator[None]:
    """A test that fails half-way can leave node processes behind (a launch, a soak); on the run's
    one DDS domain they would feed every later test. Whatever ``pandahrc`` process is left when a
    test ends is killed (an X server a module keeps is not a ``pandahrc`` process)."""
    yield
    for pid in _descendants(os.getpid()):
        with contextlib.suppress(OSError):
            if b"pandahrc" in Path(f"/proc/{pid}/cmdline").read_bytes():
                os.kill(pid, signal.SIGKILL)


@pytest.fixture
def ros(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> Iterator[Any]:
    """An initialised rclpy context for one test (in the module's ``DOMAIN`` when it has one)."""
    import rclpy

    domain = getattr(request.module, "DOMAIN", None)
    if domain is not None:
        monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))

    rclpy.init(args=[])
    try:
        yield rclpy
    finally:
        rclpy.try_shutdown()


def spin_until(executor: Any, condition: Callable[[], bool], timeout: float = 10.0) -> bool:
    """Spin ``executor`` until ``condition()`` or ``timeout`` seconds of wall time."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        executor.spin_once(timeout_sec=0.01)
    return condition()


def side_domain(offset: int) -> str:
    """A DDS domain of this run's own for a test that needs one apart from the session's.

    Derived from the session's ``ROS_DOMAIN_ID`` (itself unique per run), so parallel runs on
    one machine never share a domain; valid Fast DDS domain ids are 0-232.
    """
    return str((int(os.environ["ROS_DOMAIN_ID"]) + 17 * offset) % 200 + 1)
