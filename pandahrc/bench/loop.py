"""``pandahrc bench loop``: hardware + impedance controller, composed vs one process per node.

Measures, per layout: lockstep real-time factor (simulated / wall time while stepping),
real-time-mode ``control_command_success_rate`` (fraction of 1 kHz cycles that had a fresh
command, over the whole run, and the final 100-cycle value libfranka reports), and the
per-step compute time of each node (median, p99) in seconds.

The processes layout runs both nodes with the caller's ``PANDAHRC_GC``, ``PANDAHRC_CPUS`` and
``PANDAHRC_RT_PRIORITY`` (:func:`caller_variant`; its JSON's ``settings`` say which); the tail
study runs each of :data:`TAIL_VARIANTS` instead.

The ``direct`` block is the same cycle (the impedance stage on the plant's closed loop) without
ROS (:mod:`pandahrc.bench.direct_loop`) in the same run, and ``direct_over_composed_rtf`` their ratio.

The ``suite`` block runs the ``teach_session`` chain (every node of the demo, composed, lockstep)
plain and recording every topic into an MCAP bag, ``--suite-rounds`` pairs (plain first in the
first, recorded first in the second, and so on), each run in a process of its own, and reports
both real-time factors of the chain (simulated time over the chain's wall time, start-up
excluded; medians over the rounds) and the recording's extra wall time (the median of the
rounds' ratios; each round in ``rounds``): a VM whose speed drifts between runs is compared
within a round.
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
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pandahrc.bench.machine import CpuSteal, StealSampler, finish_machine_info, machine_info
from pandahrc.cli.argument_types import non_negative_float, output_file, positive_float, positive_int
from pandahrc.nodes.process_settings import from_environment
from pandahrc.ros.environment import udp_only_profile


@dataclass(frozen=True)
class TailVariant:
    """Process settings of the two-process realtime run (see :mod:`pandahrc.nodes.process_settings`)."""

    name: str
    gc: str = "freeze"
    spin_margin: float = 0.0
    cpus: dict[str, str] = field(default_factory=dict)
    rt_priority: int = 0
    dds_transports: str = ""

    def environment(self, role: str) -> dict[str, str]:
        env = dict(os.environ, PANDAHRC_GC=self.gc)
        for key in ("PANDAHRC_CPUS", "PANDAHRC_RT_PRIORITY"):
            env.pop(key, None)
        if role in self.cpus:
            env["PANDAHRC_CPUS"] = self.cpus[role]
        if self.rt_priority:
            env["PANDAHRC_RT_PRIORITY"] = str(self.rt_priority)
        if self.dds_transports == "UDPv4":
            env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(udp_only_profile())
            env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"  # the profile decides
        return env


def caller_variant(env: dict[str, str] | None = None) -> TailVariant:
    """The nodes' defaults with the caller's own ``PANDAHRC_GC``, ``PANDAHRC_CPUS`` and
    ``PANDAHRC_RT_PRIORITY`` (for both processes), what ``processes()`` runs when no variant is
    given; ``ValueError`` with the reason for a wrong value (:mod:`pandahrc.nodes.process_settings`)."""
    settings = from_environment(env)
    cpus = ",".join(str(c) for c in settings.cpus)
    return TailVariant(
        "caller",
        gc=settings.gc,
        cpus={"hardware": cpus, "controller": cpus} if cpus else {},
        rt_priority=settings.rt_priority,
    )


TAIL_VARIANTS = (
    TailVariant("plain", gc="default"),
    TailVariant("udp_only", dds_transports="UDPv4"),
    TailVariant("sleep_then_spin", spin_margin=0.0002),
    TailVariant("always_poll", spin_margin=0.001),
    TailVariant("sched_fifo", rt_priority=10),
    TailVariant("affinity", cpus={"hardware": "1", "controller": "0"}),
    TailVariant("gc_freeze"),
)
"""Each alone against ``plain``; the last is what the nodes do by default (gc freeze, only wait
between ticks, the shipped loopback profile's shared memory and UDP, any CPU, normal scheduler);
``udp_only`` leaves shared memory out of that profile."""


def tail_study(sim_time: float) -> dict[str, Any]:
    """The two-process realtime run under each :data:`TAIL_VARIANTS` entry, one after another."""
    out: dict[str, Any] = {}
    for variant in TAIL_VARIANTS:
        print(f"[bench loop] tail study {variant.name}: realtime {sim_time} s ...", flush=True)
        r = processes("realtime", sim_time, variant)
        out[variant.name] = {
            k: r.get(k)
            for k in (
                "success_rate_overall",
                "control_command_success_rate",
                "reflex_errors",
                "late_ticks",
                "cycles_skipped",
                "hardware_step_time",
                "controller_step_time",
            )
        }
    return out


def tail_figure(study: dict[str, Any], path: Path) -> Path:
    """Success rate and the hardware's / controller's p99 step time per process setting."""
    from pandahrc.report.plotting import new_figure, save

    names = list(study)
    x = np.arange(len(names))
    fig = new_figure(10.0, 4.0)
    ax, ax2 = fig.subplots(1, 2)
    ax.bar(x, [study[n]["success_rate_overall"] or 0.0 for n in names], color="tab:blue")
    for i, n in enumerate(names):
        if study[n]["reflex_errors"]:
            ax.annotate("reflex", (x[i], 0.02), ha="center", rotation=90, color="tab:red", fontsize=8)
    ax.set_xticks(x, names, rotation=20, fontsize=8)
    ax.set_ylim(0, 1.02)
    ax.set_ylabel("fresh-command cycles / cycles")
    ax.set_title("two processes, wall-clock 1 kHz")
    for dx, role, color in ((-0.2, "hardware", "tab:grey"), (0.2, "controller", "tab:orange")):
        p99 = [(study[n][f"{role}_step_time"] or {}).get("p99") or 0.0 for n in names]
        ax2.bar(x + dx, np.asarray(p99) * 1e3, 0.4, color=color, label=f"{role} p99")
    ax2.axhline(1.0, color="k", lw=0.8, ls="--")
    ax2.set_xticks(x, names, rotation=20, fontsize=8)
    ax2.set_yscale("log")
    ax2.set_ylabel("step time p99 [ms] (the cycle is 1 ms)")
    ax2.legend(fontsize=7)
    return save(fig, path)


def _stats(times: Iterable[float]) -> dict[str, float | None]:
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


def processes(
    mode: str,
    sim_time: float,
    variant: TailVariant | None = None,
) -> dict[str, Any]:
    """Hardware and controller as two ``pandahrc run`` processes (``variant``: their settings;
    default: the caller's, :func:`caller_variant`)."""
    variant = variant or caller_variant()
    tmp = Path(tempfile.mkdtemp(prefix="pandahrc_bench_"))
    hw_stats, ctrl_stats = tmp / "hw.json", tmp / "ctrl.json"
    exe = [sys.executable, "-m", "pandahrc.cli.main", "run"]
    ctrl = subprocess.Popen(
        [*exe, "cartesian_impedance_controller", "--ros-args", "-p", f"stats_file:={ctrl_stats}"],
        env=variant.environment("controller"),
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
            "-p",
            f"spin_margin:={variant.spin_margin}",
        ],
        env=variant.environment("hardware"),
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
    out["settings"] = {
        "name": variant.name,
        "gc": variant.gc,
        "cpus": dict(variant.cpus),
        "rt_priority": variant.rt_priority,
        "spin_margin": variant.spin_margin,
    }
    return out


def suite_run(sim_time: float, record: str | None) -> dict[str, Any]:
    """One run of the ``teach_session`` chain for ``sim_time`` s in this process, recording every
    topic to ``record`` if given: its real-time factor, wall time and digest."""
    from pandahrc.experiments.learning.tasks import load_task
    from pandahrc.experiments.teach.session import chain_spec, session_scene
    from pandahrc.ros.transport import default_transport
    from pandahrc.scenarios.chain import run_chain
    from pandahrc.scenarios.context import ScenarioContext
    from pandahrc.scenarios.loader import apply_overrides, load_scenario

    spec = apply_overrides(load_scenario("teach_session"), [f"duration={sim_time}"])
    task = load_task(str(spec["task"]), dof=7)
    cspec = chain_spec(spec, task, session_scene(task, spec))
    ctx = ScenarioContext("teach_session", cspec, "lockstep", 0, record, False, None, default_transport())
    chain = run_chain(ctx)
    entry: dict[str, Any] = {
        "real_time_factor": chain.extra["chain_real_time_factor"],
        "wall_time": chain.extra["wall_time_chain"],
        "digest": chain.digest,
    }
    if "recording" in chain.extra:
        entry["messages_recorded"] = int(sum(chain.extra["recording"].get("counts", {}).values()))
    return entry


_SUITE_CHILD = """
import json, sys
from pandahrc.bench.loop import suite_run
print("SUITE_RUN " + json.dumps(suite_run(float(sys.argv[1]), sys.argv[2] or None)), flush=True)
"""


def _suite_run_in_child(sim_time: float, record: str | None) -> dict[str, Any]:
    """:func:`suite_run` in a new process, so that each run starts as a node process would and
    none inherits what an earlier one left (in one process, a plain 5 s chain took 11.2-13.2 s
    wall after plain runs and 14.9-15.3 s after a recorded one, one sequence each)."""
    proc = subprocess.run(
        [sys.executable, "-c", _SUITE_CHILD, str(sim_time), record or ""],
        capture_output=True,
        text=True,
    )
    lines = [line for line in proc.stdout.splitlines() if line.startswith("SUITE_RUN ")]
    if proc.returncode != 0 or not lines:
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"bench loop suite: the teach_session run failed (exit {proc.returncode}): {tail}")
    return dict(json.loads(lines[-1].removeprefix("SUITE_RUN ")))


def suite(sim_time: float, rounds: int = 1) -> dict[str, Any]:
    """The ``teach_session`` chain for ``sim_time`` s, plain and recording every topic, ``rounds``
    pairs, each run in a process of its own.

    The order inside a pair alternates (plain first, then recorded first, ...): this VM's
    speed drifts by up to 2x within minutes, and a drift in one direction would otherwise
    favour whichever run comes second in every pair."""
    pairs: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="pandahrc_suite_") as tmp:
        for r in range(rounds):
            pair: dict[str, Any] = {}
            runs = [("plain", None), ("recorded", str(Path(tmp) / f"bag_{r}"))]
            if r % 2:
                runs.reverse()
            pair["first"] = runs[0][0]
            for label, record in runs:
                print(
                    f"[bench loop] suite {label} ({r + 1}/{rounds}): teach_session chain {sim_time} s ...",
                    flush=True,
                )
                pair[label] = _suite_run_in_child(sim_time, record)
            pair["recording_extra_wall_time"] = (
                pair["recorded"]["wall_time"] / pair["plain"]["wall_time"] - 1.0
            )
            pairs.append(pair)
    out: dict[str, Any] = {"scenario": "teach_session", "sim_time": sim_time}
    for label in ("plain", "recorded"):
        out[label] = {
            key: float(np.median([p[label][key] for p in pairs])) for key in ("real_time_factor", "wall_time")
        }
        out[label]["digest"] = pairs[0][label]["digest"]
    out["recorded"]["messages_recorded"] = pairs[0]["recorded"].get("messages_recorded")
    out["recording_extra_wall_time"] = float(np.median([p["recording_extra_wall_time"] for p in pairs]))
    digests = {p[label]["digest"] for p in pairs for label in ("plain", "recorded")}
    out["same_digest"] = len(digests) == 1
    out["rounds"] = pairs
    return out


def run(
    lockstep_time: float,
    realtime_time: float,
    layouts: list[str],
    suite_time: float | None = None,
    tail_time: float | None = None,
    suite_rounds: int = 1,
) -> dict[str, Any]:
    steal = CpuSteal()
    results: dict[str, Any] = {"machine": machine_info(), "units": "seconds; rates are fractions"}
    for layout in layouts:
        fn = composed if layout == "composed" else processes
        print(f"[bench loop] {layout}: lockstep {lockstep_time} s ...", flush=True)
        lock = fn("lockstep", lockstep_time)
        print(f"[bench loop] {layout}: realtime {realtime_time} s ...", flush=True)
        rt_steal, sampler = CpuSteal(), StealSampler().start()
        try:
            rt = fn("realtime", realtime_time)
        finally:
            sampler.stop()
        rt["cpu_steal_fraction"] = rt_steal.fraction()
        rt.update(sampler.summary())
        results[layout] = {"lockstep": lock, "realtime": rt}
    if "composed" in results:
        c = results["composed"]
        results["real_time_factor"] = c["lockstep"]["real_time_factor"]
        results["success_rate"] = c["realtime"]["success_rate_overall"]
    if "composed" in results and "processes" in results:
        a, b = results["composed"]["lockstep"], results["processes"]["lockstep"]
        if a.get("real_time_factor") and b.get("real_time_factor"):
            results["composed_over_processes_rtf"] = a["real_time_factor"] / b["real_time_factor"]
    from pandahrc.bench.direct_loop import direct_loop

    print(f"[bench loop] direct (no ROS): {lockstep_time} s ...", flush=True)
    direct = direct_loop(lockstep_time)
    results["direct"] = {k: v for k, v in direct.items() if k != "digest"}
    if "composed" in results and results["composed"]["lockstep"].get("real_time_factor"):
        # what the messages cost: the same cycle without ROS over the composed chain
        results["direct_over_composed_rtf"] = (
            direct["real_time_factor"] / results["composed"]["lockstep"]["real_time_factor"]
        )
    if suite_time:
        results["suite"] = suite(suite_time, suite_rounds)
    if tail_time:
        results["tail_study"] = tail_study(tail_time)
    finish_machine_info(results["machine"], steal)
    return results


def handler(args: argparse.Namespace) -> int:
    from pandahrc.ros.environment import configure_dds_environment

    configure_dds_environment()
    os.environ.setdefault("ROS_DOMAIN_ID", "42")
    layouts = ["composed", "processes"] if args.layout == "both" else [args.layout]
    if "processes" in layouts:
        caller_variant()  # a wrong PANDAHRC_* value: one line before anything runs
    results = run(
        args.lockstep_time,
        args.realtime_time,
        layouts,
        args.suite_time or None,
        args.tail_study or None,
        suite_rounds=args.suite_rounds,
    )
    text = json.dumps(results, indent=2, default=float)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")
    if args.figure and "tail_study" in results:
        print(f"figure: {tail_figure(results['tail_study'], Path(args.figure))}")
    return 0


def register(bench_subparsers: Any) -> None:
    p = bench_subparsers.add_parser("loop", help="1 kHz loop: real-time factor, success rate, step times")
    p.add_argument("--json", type=output_file, metavar="FILE")
    p.add_argument(
        "--lockstep-time", type=positive_float, default=10.0, help="simulated seconds per lockstep run"
    )
    p.add_argument("--realtime-time", type=positive_float, default=30.0, help="seconds per real-time run")
    p.add_argument("--layout", choices=("composed", "processes", "both"), default="both")
    p.add_argument(
        "--suite-time",
        type=non_negative_float,
        default=16.0,
        help="simulated seconds of the teach_session chain, plain and recorded (0: skip the suite)",
    )
    p.add_argument(
        "--suite-rounds",
        type=positive_int,
        default=1,
        help="plain / recorded pairs of the suite, in alternating order (medians reported)",
    )
    p.add_argument(
        "--tail-study",
        type=non_negative_float,
        default=0.0,
        metavar="S",
        help="also run the two-process realtime loop S s under each process setting (0: skip)",
    )
    p.add_argument(
        "--figure", type=output_file, metavar="PNG", help="draw the tail study here (with --tail-study)"
    )
    p.set_defaults(func=handler)
