"""``pandahrc bench messages``: each 1 kHz message type through the ordinary and the fast path.

One process, one EventsExecutor, one publisher and one subscription per path on a loopback
topic of the type's own. One round is: make the message from numpy values (``codec.message``
or ``codec.encode``), publish it, spin until the subscription's callback has the typed sample
(``codec.from_message`` or ``codec.decode``). Every path runs :data:`BLOCK` rounds in a row,
then the next path, and so on in turn until each has its rounds: all see the same machine load,
and no path pays for the caches another one filled (alternating single rounds slows the fast
path by a third: the ordinary path's objects evict what it had warm). The JSON gives the
median and p99 of each and the ratio of medians (ordinary / fast).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pandahrc.bench.machine import CpuSteal, finish_machine_info, machine_info
from pandahrc.cli.argument_types import output_file, positive_int
from pandahrc.model.limits import JOINT_NAMES
from pandahrc.ros.codecs import (
    ClockCodec,
    FixedLayoutCodec,
    Float64Codec,
    Float64MultiArrayCodec,
    JointStateCodec,
    PointStampedCodec,
    PoseStampedCodec,
    UInt8Codec,
    WrenchStampedCodec,
)


@dataclass(frozen=True)
class Case:
    """One message type: its codec and the ``encode``/``message`` arguments for round ``i``."""

    name: str
    codec: FixedLayoutCodec[Any]
    values: Callable[[int], tuple[Any, ...]]


BLOCK = 250
"""Rounds a path runs in a row before the next path's turn."""


def cases() -> list[Case]:
    """The layouts the nodes publish at 1 kHz (the hardware state is the largest)."""
    rng = np.random.default_rng(0)
    v7, v6, v3, v4 = rng.normal(size=7), rng.normal(size=6), rng.normal(size=3), rng.normal(size=4)
    v4 /= np.linalg.norm(v4)
    v14 = rng.normal(size=14)
    return [
        Case("JointState", JointStateCodec(7, 7, 7, names=JOINT_NAMES), lambda i: (i, v7, v7, v7)),
        Case("JointState_effort", JointStateCodec(0, 0, 7, names=JOINT_NAMES), lambda i: (i, None, None, v7)),
        Case("WrenchStamped", WrenchStampedCodec("panda_K"), lambda i: (i, v6)),
        Case("PoseStamped", PoseStampedCodec("panda_link0"), lambda i: (i, v3, v4)),
        Case("PointStamped", PointStampedCodec("panda_link0"), lambda i: (i, v3)),
        Case("Clock", ClockCodec(), lambda i: (i,)),
        Case("Float64MultiArray", Float64MultiArrayCodec(14, (("error_force", 14, 14),)), lambda i: (v14,)),
        Case("Float64", Float64Codec(), lambda i: (float(i),)),
        Case("UInt8", UInt8Codec(), lambda i: (i % 256,)),
    ]


def _stats(times: list[float]) -> dict[str, float]:
    arr = np.asarray(times, dtype=float)
    return {"median": float(np.median(arr)), "p99": float(np.percentile(arr, 99))}


def measure(rounds: int, warmup: int = 250) -> dict[str, Any]:
    """Median and p99 seconds per round of each case on both paths, in one rclpy context."""
    import rclpy

    from pandahrc.nodes.composition import make_executor
    from pandahrc.ros.transport import STATE_QOS, Outlet, subscribe

    rclpy.init(args=[])
    try:
        node = rclpy.create_node("bench_messages", use_global_arguments=False)
        ex = make_executor()
        ex.add_node(node)
        paths: dict[str, dict[str, Any]] = {}
        for case in cases():
            for path in ("ordinary", "fast"):
                got: list[Any] = []
                topic = f"/bench_messages/{case.name}/{path}"
                fast = path == "fast"
                outlet = Outlet(node, case.codec, topic, STATE_QOS, fast)
                subscribe(node, case.codec, topic, got.append, STATE_QOS, fast)
                paths[f"{case.name}/{path}"] = {"outlet": outlet, "got": got, "case": case, "times": []}
        end = time.monotonic() + 5.0
        outlets = [p["outlet"] for p in paths.values()]
        while time.monotonic() < end and any(o.get_subscription_count() < 1 for o in outlets):
            ex.spin_once(timeout_sec=0.01)
        block = max(1, min(BLOCK, rounds))
        for first in range(-warmup, rounds, block):
            for entry in paths.values():  # each path runs a block of rounds on its own
                got, outlet, case = entry["got"], entry["outlet"], entry["case"]
                for i in range(first, min(first + block, rounds)):
                    values = case.values(i)
                    got.clear()
                    t0 = time.perf_counter()
                    outlet.publish(*values)
                    while not got:
                        ex.spin_once(timeout_sec=0.1)
                    if i >= 0:
                        entry["times"].append(time.perf_counter() - t0)
        ex.remove_node(node)
        node.destroy_node()
        ex.shutdown()
    finally:
        rclpy.try_shutdown()
    out: dict[str, Any] = {}
    for case in cases():
        ordinary = _stats(paths[f"{case.name}/ordinary"]["times"])
        fast_path = _stats(paths[f"{case.name}/fast"]["times"])
        ratio = ordinary["median"] / fast_path["median"]
        out[case.name] = {"ordinary": ordinary, "fast": fast_path, "ratio": ratio}
    return out


def figure(messages: dict[str, Any], path: Path) -> Path:
    """Median and p99 per type, both paths side by side (log scale), the ratio on top."""
    from pandahrc.report.plotting import new_figure, save

    names = list(messages)
    x = np.arange(len(names))
    fig = new_figure(10.0, 4.0)
    ax = fig.subplots()
    for dx, path_name, color in ((-0.2, "ordinary", "tab:grey"), (0.2, "fast", "tab:blue")):
        med = [messages[n][path_name]["median"] * 1e6 for n in names]
        p99 = [messages[n][path_name]["p99"] * 1e6 for n in names]
        ax.bar(x + dx, med, 0.4, color=color, label=f"{path_name}, median")
        ax.plot(x + dx, p99, "v", color=color, label=f"{path_name}, p99")
    for i, n in enumerate(names):
        ax.annotate(
            f"{messages[n]['ratio']:.1f}x",
            (x[i], messages[n]["ordinary"]["median"] * 1e6),
            textcoords="offset points",
            xytext=(0, 4),
            ha="center",
            fontsize=8,
        )
    ax.set_xticks(x, names, rotation=20, fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("make + publish + deliver + take [us]")
    ax.set_title("one message, one process: ordinary rclpy objects vs fixed-layout CDR bytes")
    ax.legend(fontsize=7)
    return save(fig, path)


def run(args: argparse.Namespace) -> int:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    steal = CpuSteal()
    info = machine_info()
    messages = measure(args.rounds)
    finish_machine_info(info, steal)
    result = {
        "machine": info,
        "rounds": args.rounds,
        "messages": messages,
        "min_ratio": min(m["ratio"] for m in messages.values()),
    }
    print(f"{'type':<20} {'ordinary us':>12} {'fast us':>9} {'ratio':>6}   (median; p99 ordinary/fast)")
    for name, m in messages.items():
        o, f = m["ordinary"], m["fast"]
        print(
            f"{name:<20} {o['median'] * 1e6:12.1f} {f['median'] * 1e6:9.1f} {m['ratio']:6.2f}"
            f"   (p99 {o['p99'] * 1e6:.1f} / {f['p99'] * 1e6:.1f})"
        )
    print(f"min_ratio {result['min_ratio']:.2f}")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    if args.figure:
        print(f"figure: {figure(messages, Path(args.figure))}")
    return 0


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "messages", help="each 1 kHz message type: ordinary vs fast path (make, publish, deliver, take)"
    )
    p.add_argument("--rounds", type=positive_int, default=5000, help="measured rounds per path and type")
    p.add_argument("--json", type=output_file, default=None, help="write the results here")
    p.add_argument("--figure", type=output_file, default=None, metavar="PNG", help="draw the results here")
    p.set_defaults(func=run)
