"""Running nodes: one per process (``ros2 run``-style) or several composed in one process.

Both layouts use ``rclpy.experimental.EventsExecutor`` (the C++ event-driven executor):
composed nodes exchange messages in-process through the same DDS topics, so nothing but the
latency differs between layouts. SIGINT/SIGTERM end the spin cleanly and every node's
``destroy_node`` runs (recorders close their files).
"""

from __future__ import annotations

import gc
import math
import os
import re
import signal
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import rclpy
import yaml
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from pandahrc.nodes.process_settings import (
    applied,
    collect_in_slack,
    freeze_after_start_up,
    scheduling_from_environment,
)
from pandahrc.ros.environment import configure_dds_environment

NodeFactory = Callable[..., Node]


def make_executor() -> Any:
    from rclpy.experimental import EventsExecutor

    return EventsExecutor()


MIN_SPINS_PER_TICK = 3
"""Executor turns between two ticks, at least: the state's delivery, the command's, one spare."""

RESYNC_LATENESS = 0.05
"""A tick that starts more than this late [s wall] (or more than one period, if that is longer)
restarts the schedule instead of catching up; the cycles in between are skipped."""


def spin_paced(
    executor: Any,
    tick_nodes: Sequence[Any],
    until: Callable[[], bool] | None = None,
    period: float | None = None,
    stop: Callable[[], bool] | None = None,
    spin_margin: float | None = None,
) -> None:
    """Call every ``tick_nodes[i].realtime_tick()`` each ``period`` s of wall time, and run the
    executor's callbacks in between, all in this thread (one GIL holder, no ping-pong).

    Between ticks the loop waits for callbacks (``spin_once`` with a timeout) until
    ``spin_margin`` s before the next tick, then polls without sleeping: the margin absorbs
    the wake-up latency of a sleeping thread. ``spin_margin >= period`` polls all the time
    (one core busy; on a VM an idle vCPU between ticks makes every step slower); ``0`` only
    sleeps. ``None`` takes the first tick node's ``spin_margin`` attribute, else ``period``.
    A tick that is due and only waits for its executor turns polls them, whatever the margin,
    so a loop that only waits catches up as fast as one that polls.

    Without ``period`` the first node's ``tick_period`` (the hardware node's 1 ms / speed factor)
    is read again at every tick, so a speed change applies from the next cycle; 1 ms without one.

    With :mod:`~pandahrc.nodes.process_settings` ``gc=freeze`` applied, the collector is off
    during the loop and the young generations are collected right after every 50th tick.

    Between two ticks the executor gets at least :data:`MIN_SPINS_PER_TICK` turns, so a
    composed controller can answer a state (take it, publish the command, the hardware takes
    that) even when the ticks run late.

    Behind schedule, the loop catches up, but never faster than the states are answered: a
    tick comes once the first tick node's ``answered()`` is true (the command for the last
    state has arrived) or a whole period after the previous tick. A real Panda runs its cycle
    on its own computer and is never late; here the simulator shares the machine with the
    controllers, and when the hypervisor takes its vCPU away for a few milliseconds a plain
    catch-up burst would publish states faster than a controller in another process can
    answer (20 in a row is a ``communication_constraints_violation`` the controller did not
    cause). Every state still gets a full period before it counts as missed. A tick more than
    :data:`RESYNC_LATENESS` late does not catch up: the cycles in between are not run
    (simulated time falls behind the wall clock by as much), the schedule restarts from it, and
    the count goes to the first tick node's ``skip_cycles(n)``, if it has one.
    """

    def tick_period() -> float:
        if period is not None:
            return period
        return float(getattr(tick_nodes[0], "tick_period", 1e-3)) if tick_nodes else 1e-3

    if spin_margin is None:
        first = tick_period()
        spin_margin = float(getattr(tick_nodes[0], "spin_margin", first)) if tick_nodes else first
    first_node = tick_nodes[0] if tick_nodes else None
    skip_cycles = getattr(first_node, "skip_cycles", None)
    answered = getattr(first_node, "answered", None)
    manage_gc = applied().gc == "freeze" and gc.isenabled()
    if manage_gc:
        gc.disable()
    next_t = time.perf_counter()
    last_tick = -math.inf
    step = tick_period()
    ticks = spins = 0
    try:
        while rclpy.ok():
            now = time.perf_counter()
            behind = now >= next_t
            # behind schedule, a state waits for its answer or a whole period
            due = behind and (answered is None or now >= last_tick + step or answered())
            if due and spins >= MIN_SPINS_PER_TICK:
                spins = 0
                last_tick = now
                for node in tick_nodes:
                    node.realtime_tick()
                step = tick_period()
                late = now - next_t
                if late > max(RESYNC_LATENESS, step):
                    next_t = now + step
                    if skip_cycles is not None:
                        skip_cycles(int(late / step))
                else:
                    next_t += step
                ticks += 1
                if ticks % 10 == 0 and ((until is not None and until()) or (stop is not None and stop())):
                    return
                if manage_gc and ticks % 50 == 0:
                    collect_in_slack()
                continue
            wake = last_tick + step if behind and answered is not None else next_t
            if not due and wake - now > spin_margin:
                executor.spin_once(timeout_sec=wake - now - spin_margin)
            else:  # a due tick waits only for its executor turns, never for a timeout
                executor.spin_once(timeout_sec=0.0)
            spins += 1
    finally:
        if manage_gc:
            gc.enable()


def spin_until_shutdown(nodes: Sequence[Node], until: Callable[[], bool] | None = None) -> None:
    """Spin ``nodes`` on one EventsExecutor until Ctrl-C/SIGTERM or ``until()`` is true.

    Nodes with ``paced = True`` (the hardware node in real-time mode) are ticked at 1 kHz.
    """
    executor = make_executor()
    for node in nodes:
        executor.add_node(node)
    stop = {"flag": False}

    def _sigterm(signum: int, frame: Any) -> None:
        stop["flag"] = True

    # Ctrl-C and SIGTERM set a flag checked between callbacks: no KeyboardInterrupt is ever
    # raised inside a callback, and every node's destroy_node runs (files close cleanly).
    previous = signal.signal(signal.SIGTERM, _sigterm)
    previous_int = signal.signal(signal.SIGINT, _sigterm)
    paced = [n for n in nodes if getattr(n, "paced", False)]
    try:
        if paced:
            spin_paced(executor, paced, until, stop=lambda: stop["flag"])
        while rclpy.ok() and not stop["flag"] and not (until is not None and until()):
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        signal.signal(signal.SIGINT, previous_int)
        for node in nodes:
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()


def rcl_error_text(exc: BaseException) -> str:
    """rcl's error as one line, without its C source locations (``, at /path/file.c:123``)."""
    text = " ".join(str(exc).split())
    text = re.sub(r",? at [^ ,]+\.c:\d+", "", text)
    return f"ROS arguments refused: {text.removeprefix('failed to initialize rcl: ')}"


def _init_holding_stderr(argv: Sequence[str]) -> tuple[RuntimeError | None, bytes]:
    """``rclpy.init(argv)`` with stderr (file descriptor 2) held: rcl logs its own lines about bad
    ROS arguments before it raises, so a refusal can be one line and a success passes them on.
    Returns rcl's error (None on success) and what it wrote."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        error: RuntimeError | None = None
        try:
            rclpy.init(args=list(argv))
        except RuntimeError as exc:  # rcl's RCLError: a rule or a params file it cannot parse
            error = exc
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        held.seek(0)
        return error, held.read()


def run_single(factory: NodeFactory, args: Sequence[str] | None = None) -> None:
    """Console-script entry: ``<node> [--ros-args ...]``."""
    configure_dds_environment()
    argv = list(sys.argv if args is None else args)
    try:
        settings = scheduling_from_environment()
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    error, rcl_output = _init_holding_stderr(argv)
    if error is not None:
        print(f"error: {rcl_error_text(error)}", file=sys.stderr)
        raise SystemExit(2) from None
    if rcl_output:
        os.write(2, rcl_output)
    try:
        node = factory()
        freeze_after_start_up(settings)
    except ValueError as exc:  # invalid start-up parameter
        print(f"error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        raise SystemExit(2) from None
    try:
        spin_until_shutdown([node])
    finally:
        rclpy.try_shutdown()


def ros_args_for(entry: Mapping[str, Any]) -> list[str]:
    """``--ros-args`` for one launch or scenario node entry (name, remap, params_file, parameters)."""
    args = ["--ros-args"]
    if entry.get("name"):
        args += ["-r", f"__node:={entry['name']}"]
    for a, b in (entry.get("remap") or {}).items():
        args += ["-r", f"{a}:={b}"]
    if entry.get("params_file"):
        args += ["--params-file", str(entry["params_file"])]
    for k, v in (entry.get("parameters") or {}).items():
        args += [
            "-p",
            f"{k}:={yaml.safe_dump(v, default_flow_style=True).strip().removesuffix('...').strip()}",
        ]
    return args
