"""Settings of one node process that shorten the 1 kHz tail on a shared machine.

Read from the environment once per process (``pandahrc run``, ``pandahrc launch``, the
console scripts): the scheduling settings before ``rclpy.init``, so that every thread DDS
starts afterwards (its receive and event threads) inherits them; the collector setting after
the nodes are made, before the process spins:

``PANDAHRC_GC`` = ``freeze`` (default) | ``default``
    ``freeze``: :func:`gc.freeze` after start-up, so the objects of rclpy, MuJoCo, pinocchio
    and the nodes sit in the permanent generation and no collection in the cycle walks them;
    a paced loop also keeps the collector off during its cycles and collects the young
    generations in the slack after a tick (:func:`collect_in_slack`). ``default`` leaves
    Python's collector as it is.
``PANDAHRC_CPUS`` = e.g. ``1`` or ``0,1``
    :func:`os.sched_setaffinity` of this process (unset: every CPU).
``PANDAHRC_RT_PRIORITY`` = 1..99
    ``SCHED_FIFO`` at that priority (needs ``CAP_SYS_NICE`` or an ``rtprio`` limit, as
    libfranka's own real-time thread does); without the right the process says so in one
    line and runs under the normal scheduler. Unset: the normal scheduler.

A wrong value is a ``ValueError`` naming the variable (the CLI answers it with exit 2).
"""

from __future__ import annotations

import atexit
import gc
import os
import sys
from dataclasses import dataclass

GC_MODES = ("freeze", "default")


@dataclass(frozen=True)
class ProcessSettings:
    """What :func:`apply` does to this process."""

    gc: str = "freeze"
    cpus: tuple[int, ...] = ()
    rt_priority: int = 0


def from_environment(env: dict[str, str] | None = None) -> ProcessSettings:
    """The settings the ``PANDAHRC_*`` variables ask for (``ValueError`` with the reason)."""
    env = dict(os.environ if env is None else env)
    mode = env.get("PANDAHRC_GC", "freeze").strip() or "freeze"
    if mode not in GC_MODES:
        raise ValueError(f"PANDAHRC_GC must be one of {', '.join(GC_MODES)}, got {mode!r}")
    cpus: tuple[int, ...] = ()
    text = env.get("PANDAHRC_CPUS", "").strip()
    if text:
        try:
            cpus = tuple(int(c) for c in text.split(","))
        except ValueError:
            raise ValueError(f"PANDAHRC_CPUS must be CPU indices like 0 or 0,1, got {text!r}") from None
        count = os.cpu_count() or 1
        bad = [c for c in cpus if not 0 <= c < count]
        if bad:
            raise ValueError(f"PANDAHRC_CPUS: this machine has CPUs 0..{count - 1}, got {bad}")
    priority = 0
    text = env.get("PANDAHRC_RT_PRIORITY", "").strip()
    if text:
        try:
            priority = int(text)
        except ValueError:
            raise ValueError(f"PANDAHRC_RT_PRIORITY must be an integer 1..99, got {text!r}") from None
        if not 1 <= priority <= 99:
            raise ValueError(f"PANDAHRC_RT_PRIORITY must be 1..99, got {priority}")
    return ProcessSettings(gc=mode, cpus=cpus, rt_priority=priority)


_APPLIED = ProcessSettings(gc="default")


def apply_scheduling(settings: ProcessSettings) -> list[str]:
    """CPU affinity and ``SCHED_FIFO`` of the calling thread, inherited by the threads it starts
    later; returns one line per setting that could not be had."""
    notes: list[str] = []
    if settings.cpus:
        os.sched_setaffinity(0, set(settings.cpus))
    if settings.rt_priority:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(settings.rt_priority))
        except PermissionError:
            notes.append(
                f"SCHED_FIFO {settings.rt_priority} refused (no CAP_SYS_NICE or rtprio limit): "
                "running under the normal scheduler"
            )
    return notes


def freeze_after_start_up(settings: ProcessSettings) -> None:
    """With ``gc='freeze'``: collect once and move every object made so far to the permanent
    generation."""
    global _APPLIED
    if settings.gc == "freeze":
        gc.collect()
        gc.freeze()
        atexit.register(release_frozen)
    _APPLIED = settings


def release_frozen() -> None:
    """Undo the freeze at the process's end (an ``atexit`` handler, after the nodes' last
    references are gone): the frozen objects are collectable again and collected, so extension
    objects inside reference cycles (proxsuite's QPs in a node's stage) are freed as usual rather
    than left to the interpreter's teardown, where nanobind lists each as leaked on stderr."""
    if gc.get_freeze_count():
        gc.unfreeze()
        gc.collect()


def scheduling_from_environment() -> ProcessSettings:
    """:func:`from_environment` and :func:`apply_scheduling` (notes to stderr); call before
    ``rclpy.init``, then :func:`freeze_after_start_up` with the result once the nodes exist."""
    settings = from_environment()
    for note in apply_scheduling(settings):
        print(f"pandahrc: {note}", file=sys.stderr)
    return settings


def realtime_policy() -> str | None:
    """``'SCHED_FIFO'`` or ``'SCHED_RR'`` when this process runs under a real-time policy, else
    None. Its threads share the policy and priority, so a thread that never sleeps keeps the
    others off its CPU (FIFO: until it sleeps; RR: for its 100 ms quantum)."""
    policy = os.sched_getscheduler(0)
    names = {os.SCHED_FIFO: "SCHED_FIFO", os.SCHED_RR: "SCHED_RR"}
    return names.get(policy)


def applied() -> ProcessSettings:
    """The settings :func:`apply` last applied in this process (``gc='default'`` before)."""
    return _APPLIED


def collect_in_slack() -> None:
    """Collect the young generations (0 and 1); a paced loop calls it right after a tick, when
    the next deadline is furthest away."""
    gc.collect(1)
