"""``pandahrc bench loop``: hardware + impedance controller, composed vs one process per node.

Measures, per layout: lockstep real-time factor (simulated / wall time while stepping),
real-time-mode ``control_command_success_rate`` (fraction of 1 kHz cycles that had a fresh
command, over the whole run, and the final 100-cycle value libfranka reports), and the
per-step compute time of each node (median, p99) in seconds.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from pandahrc.bench.machine import machine_info
from pandahrc.cli.argument_types import output_file, positive_float


def _stats(times: list[float]) -> dict[str, float | None]:
    arr = np.asarray(times, dtype=float)
    if not arr.size:
        return {"median": None, "p99": None}
    return {"median": float(np.median(arr)), "p99": float(np.percentile(arr, 99))}


def composed(mode: str, sim_time: float) -> dict[str, Any]:
    import rclpy
    from rclpy.parameter import Parameter

    from pandahrc.nodes.cartesian_impedance_controller import CartesianImpedanceControllerNode
    from pandahrc.nodes.composition import make_executor, spin_paced
    from pandahrc.nodes.hardware_node import HardwareNode

    rclpy.init(args=[])
    try:
        hw = HardwareNode(
            parameter_overrides=[
                Parameter("clock_mode", value=mode),
                Parameter("autostart", value=False),
                Parameter("max_sim_time", value=float(sim_time)),
            ],
            use_global_arguments=False,
        )
        ctrl = CartesianImpedanceControllerNode(use_global_arguments=False)
        ex = make_executor()
        ex.add_node(hw)
        ex.add_node(ctrl)
        end = time.monotonic() + 5.0
        while hw.pub_joint_states.get_subscription_count() < 1 and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        hw.start()
        limit = time.perf_counter() + 60 + 20 * sim_time
        if hw.paced:
            spin_paced(ex, [hw], until=lambda: hw.finished or time.perf_counter() > limit)
        while not hw.finished and time.perf_counter() < limit:
            ex.spin_once(timeout_sec=0.05)
        out = hw.run_stats()
        out["hardware_step_time"] = _stats(hw.step_times)
        out["controller_step_time"] = _stats(ctrl.step_times)
        for n in (hw, ctrl):
            ex.remove_node(n)
            n.destroy_node()
        ex.shutdown()
        return out
    finally:
        rclpy.try_shutdown()


def processes(mode: str, sim_time: float) -> dict[str, Any]:
    tmp = Path(tempfile.mkdtemp(prefix="pandahrc_bench_"))
    hw_stats, ctrl_stats = tmp / "hw.json", tmp / "ctrl.json"
    exe = [sys.executable, "-m", "pandahrc.cli.main", "run"]
    ctrl = subprocess.Popen(
        [*exe, "cartesian_impedance_controller", "--ros-args", "-p", f"stats_file:={ctrl_stats}"]
    )
    time.sleep(2.0)  # let the controller come up first so the first state is answered
    hw = subprocess.Popen(
        [
            *exe,
            "hardware_node",
            "--ros-args",
            "-p",
            f"clock_mode:={mode}",
            "-p",
            f"max_sim_time:={sim_time}",
            "-p",
            f"stats_file:={hw_stats}",
        ]
    )
    try:
        deadline = time.monotonic() + 30 + 30 * sim_time
        # the hardware stops stepping at max_sim_time; poll its status through a CLI echo is heavy,
        # so wait for the expected wall time with margin, then stop both and read their stats
        import rclpy
        from diagnostic_msgs.msg import DiagnosticStatus

        from pandahrc.cli.ros_context import cli_node

        seen = {"t": 0.0}
        with cli_node("bench_watch") as node:

            def cb(msg: DiagnosticStatus) -> None:
                for kv in msg.values:
                    if kv.key == "time":
                        seen["t"] = float(kv.value)

            node.create_subscription(DiagnosticStatus, "/hardware/status", cb, 10)
            while time.monotonic() < deadline and seen["t"] < sim_time - 0.011:
                rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        for p in (hw, ctrl):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in (hw, ctrl):
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
    out: dict[str, Any] = (
        json.loads(hw_stats.read_text()) if hw_stats.exists() else {"error": "no hardware stats"}
    )
    out["hardware_step_time"] = {"median": out.pop("median", None), "p99": out.pop("p99", None)}
    out.pop("max", None)
    out.pop("count", None)
    if ctrl_stats.exists():
        c = json.loads(ctrl_stats.read_text())
        out["controller_step_time"] = {"median": c.get("median"), "p99": c.get("p99")}
    return out


def run(lockstep_time: float, realtime_time: float, layouts: list[str]) -> dict[str, Any]:
    results: dict[str, Any] = {"machine": machine_info(), "units": "seconds; rates are fractions"}
    for layout in layouts:
        fn = composed if layout == "composed" else processes
        print(f"[bench loop] {layout}: lockstep {lockstep_time} s ...", flush=True)
        lock = fn("lockstep", lockstep_time)
        print(f"[bench loop] {layout}: realtime {realtime_time} s ...", flush=True)
        rt = fn("realtime", realtime_time)
        results[layout] = {"lockstep": lock, "realtime": rt}
    if "composed" in results:
        c = results["composed"]
        results["real_time_factor"] = c["lockstep"]["real_time_factor"]
        results["success_rate"] = c["realtime"]["success_rate_overall"]
    if "composed" in results and "processes" in results:
        a, b = results["composed"]["lockstep"], results["processes"]["lockstep"]
        if a.get("real_time_factor") and b.get("real_time_factor"):
            results["composed_over_processes_rtf"] = a["real_time_factor"] / b["real_time_factor"]
    return results


def handler(args: argparse.Namespace) -> int:
    from pandahrc.ros.environment import configure_dds_environment

    configure_dds_environment()
    os.environ.setdefault("ROS_DOMAIN_ID", "42")
    layouts = ["composed", "processes"] if args.layout == "both" else [args.layout]
    results = run(args.lockstep_time, args.realtime_time, layouts)
    text = json.dumps(results, indent=2, default=float)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")
    return 0


def register(bench_subparsers: Any) -> None:
    p = bench_subparsers.add_parser("loop", help="1 kHz loop: real-time factor, success rate, step times")
    p.add_argument("--json", type=output_file, metavar="FILE")
    p.add_argument(
        "--lockstep-time", type=positive_float, default=10.0, help="simulated seconds per lockstep run"
    )
    p.add_argument("--realtime-time", type=positive_float, default=30.0, help="seconds per real-time run")
    p.add_argument("--layout", choices=("composed", "processes", "both"), default="both")
    p.set_defaults(func=handler)
