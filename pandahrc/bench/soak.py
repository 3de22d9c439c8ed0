"""``pandahrc bench soak --minutes M --json FILE``: the realtime chain under faults, for M minutes.

Runs the realtime hardware node, the Cartesian impedance controller, the contact classifier, the
CBF safety filter (between the controller and the hardware, with the launch file's obstacle) and
a bag recorder as separate ``pandahrc run`` / ``pandahrc bag record`` processes; the hardware
starts paused (``start_paused``) and is resumed once every node is listed in the domain and
:data:`SETTLE_S` passed. This process
watches ``/hardware/status`` (robot mode, stepped and fresh-command cycles, refused commands),
publishes a counter the recorder records, samples every process's resident memory (RSS) once
a second, and injects one fault after another (each once the robot moves and
:data:`SETTLE_S` after the newest process start and node join), cycling through:

- ``controller_kill``: SIGKILL of the controller; the watchdog must latch a reflex, the controller
  is started again, joining over UDP only (:func:`udp_only_environment`; ``--controller-rejoin
  shared-memory`` for the way the first one joined), and, :data:`SETTLE_S` after it was seen
  joining (a join's hold then falls in the reflex), ``/hardware/error_recovery`` called until the
  robot moves again;
- ``bad_commands``: a burst of 10 torque commands with NaN and 10 of the wrong length on
  ``/hardware/torque_command``; every one must be refused (counted) and none may cause a reflex;
- ``parameter_storm``: 60 parameter sets, as fast as they are answered, to the controller, the
  classifier and the filter: valid ones (each node's own value again) and harmful ones (1e12
  stiffness, NaN, a 100000-sample window) that must be refused; afterwards every value is what it
  was;
- ``recorder_kill``: SIGKILL of the recorder; its bag is read back up to the damage and every
  counter message between the first and the last one in it must be there; a new recorder starts,
  joining over UDP only (``bag record --no-shared-memory``; ``--recorder-rejoin shared-memory``
  for the way the first one joined, which can hold the running chain's writes for a third of a
  second: :data:`JOIN_WINDOW_S`).

A fault is *recovered* when the robot moves again without a reflex that was not injected (and,
per kind, the check above holds). Reported (JSON): ``rss_growth_mb`` (summed over the processes,
from the end of each one's warm-up to the end), ``faults_injected``, ``faults_recovered``,
``unexpected_reflexes``, ``success_rate_outside_faults`` (fresh-command cycles over stepped
cycles, after warm-up, outside every fault's window; ``success_timeline`` the same in 10 s bins,
faults flagged), ``bag_messages_lost``, ``time_to_recover_s``
per fault kind, ``commands_refused``, ``cpu_percent_by_process`` (after warm-up, % of one core,
this process as ``soak``) and the machine (``pandahrc.bench.machine``).

The classifier is not in the control loop: on two cores it gets what the real-time processes
leave. It takes its inputs every :data:`CLASSIFIER_POLL_PERIOD` (``--classifier-poll-period``;
:class:`pandahrc.ros.transport.PolledInputs`): with a step per message, a classifier that falls
behind grows its executor's event queue without bound and answers parameter requests only after
it.

``--compose-filter`` runs the controller and the filter in one process (``pandahrc launch`` of
:func:`composed_launch_file`, role ``controller``): one hop and one process fewer per cycle.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pandahrc.bench.machine import CpuSteal, StealSampler, finish_machine_info, machine_info
from pandahrc.cli.argument_types import non_negative_float, output_file, positive_float
from pandahrc.cli.errors import CliError

COUNTER_TOPIC = "/soak/counter"
COUNTER_HZ = 200.0
OBSTACLE = "[0.55, 0.25, 0.35, 0.05]"  # the sphere of launch/cbf_safety_filter.launch.yaml
NOMINAL_K = "[250.0, 250.0, 250.0, 10.0, 10.0, 10.0]"  # the filter's nominal gains are the controller's
FAULT_KINDS = ("controller_kill", "bad_commands", "parameter_storm", "recorder_kill")
WINDOW_BEFORE_S, WINDOW_AFTER_S = 0.2, 1.0  # a fault's window around injection .. recovery
RECOVER_TIMEOUT_S = 120.0
JOIN_WINDOW_S = 2.0
"""A reflex this soon after a node joined the domain is reported as after a join: a joining
participant can hold a running node's DDS write for about a third of a second (measured:
326-338 ms, inside Fast DDS), 20 cycles and more (``doc/realtime.md``). So can one that has not yet
been seen in the graph: the hold comes 0.7-1.6 s after its process started, the graph shows a
node once its ``ros_discovery_info`` arrived, so the window opens when the process starts
(:func:`joining_windows`)."""
SETTLE_S = 4.0
"""A fault is injected, and the robot recovered after a controller restart, only this long after
the newest process start and node join, so that no fault overlaps a join: with one core kept
busy, a reflex came 2.6 s after a restarted controller was seen (5.05 s after its process
started), 0.6 s after the robot had been recovered at :data:`JOIN_WINDOW_S`; Fast DDS announces
a participant again every 3 s, and a node that matches it only at that announcement opens its
shared-memory port then (a likely cause, not confirmed)."""
JOIN_TIMEOUT_S = 30.0  # for a restarted controller's node to be seen in the graph
CONTROLLER_NODE = "/cartesian_impedance_controller"
CONTROLLER_TOPIC = "/cbf_safety_filter/nominal_torque"  # the controller's commands, remapped
EXPECTED_NODES = frozenset(
    {"/hardware", CONTROLLER_NODE, "/contact_classifier", "/cbf_safety_filter", "/pandahrc_bag_recorder"}
)
GRAPH_PERIOD_S = 0.1  # between two looks at the nodes in the domain
STORM_ROUNDS = 15
BURST_GAP_S = 0.025  # between bad commands: the command topic keeps the last 10 (STATE_QOS)


def _ros_run(node: str, *params: str) -> list[str]:
    args = [sys.executable, "-m", "pandahrc.cli.main", "run", node, "--ros-args"]
    for p in params:
        args += ["-p", p]
    return args


#: The soak's processes, in the order ``--rt-priority`` and ``--cpus`` name them.
ROLES = ("hardware", "controller", "classifier", "filter", "recorder")


CONTROLLER_PARAMETERS = {"stiffness": NOMINAL_K, "nullspace_stiffness": "10.0"}
CONTROLLER_REMAP = ("/hardware/torque_command", CONTROLLER_TOPIC)
FILTER_PARAMETERS = {
    "dof": "7",
    "stiffness": NOMINAL_K,
    "nullspace_stiffness": "10.0",
    "sphere_obstacles": OBSTACLE,
}


def composed_launch_file(path: Path, filter_poll_state: bool = True) -> Path:
    """A launch file (ROS 2 YAML frontend) with the soak's controller and filter, for one process
    (``pandahrc launch``, composed): the two nodes as they run as two processes."""
    import yaml

    def node(executable: str, values: dict[str, str], remap: tuple[str, str] | None) -> dict[str, Any]:
        entry: dict[str, Any] = {
            "pkg": "pandahrc",
            "exec": executable,
            "name": executable,
            "param": [{"name": k, "value": yaml.safe_load(v)} for k, v in values.items()],
        }
        if remap is not None:
            entry["remap"] = [{"from": remap[0], "to": remap[1]}]
        return {"node": entry}

    plan = {
        "launch": [
            node("cartesian_impedance_controller", CONTROLLER_PARAMETERS, CONTROLLER_REMAP),
            node("cbf_safety_filter", _filter_parameters(filter_poll_state), None),
        ]
    }
    path.write_text(yaml.safe_dump(plan, sort_keys=False))
    return path


def _filter_parameters(poll_state: bool) -> dict[str, str]:
    return {**FILTER_PARAMETERS, "poll_state": "true" if poll_state else "false"}


CLASSIFIER_POLL_PERIOD = 0.01
"""The soak's classifier takes its inputs every this long [s] (its ``poll_period``): it is not in
the control loop and gets what the real-time processes leave."""


def process_commands(
    speed_factor: float = 1.0,
    spin_margin: float | None = None,
    composed_launch: Path | None = None,
    classifier_poll_period: float = CLASSIFIER_POLL_PERIOD,
    filter_poll_state: bool = True,
) -> dict[str, list[str]]:
    """The command line of each node process of the soak (``speed_factor``: the hardware's
    simulated time per wall time; 1 is the real robot's wall-clock 1 kHz; ``spin_margin``: the
    hardware's, None for its default; ``classifier_poll_period``: the classifier's
    ``poll_period`` [s], 0 for a step per message; ``filter_poll_state``: the filter's
    ``poll_state``). With ``composed_launch`` (a
    :func:`composed_launch_file`), the controller and the filter are one process, role
    ``controller``, and there is no ``filter`` role."""
    # paused until every node joined (Soak.resume_when_joined): a join holds no moving robot
    hardware = ["clock_mode:=realtime", f"speed_factor:={speed_factor}", "start_paused:=true"]
    if spin_margin is not None:
        hardware.append(f"spin_margin:={spin_margin}")
    commands = {
        "hardware": _ros_run("hardware_node", *hardware),
        "controller": [
            *_ros_run(
                "cartesian_impedance_controller", *(f"{k}:={v}" for k, v in CONTROLLER_PARAMETERS.items())
            ),
            "-r",
            f"{CONTROLLER_REMAP[0]}:={CONTROLLER_REMAP[1]}",
        ],
        "classifier": _ros_run("contact_classifier", f"poll_period:={float(classifier_poll_period)}"),
        "filter": _ros_run(
            "cbf_safety_filter", *(f"{k}:={v}" for k, v in _filter_parameters(filter_poll_state).items())
        ),
    }
    if composed_launch is not None:
        del commands["filter"]
        commands["controller"] = [sys.executable, "-m", "pandahrc.cli.main", "launch", str(composed_launch)]
    return commands


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU time of ``pid`` so far [s] from /proc (None once it is gone)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def rss_mb(pid: int) -> float | None:
    """Resident set size of ``pid`` [MB] from /proc (None once it is gone)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


@dataclass(frozen=True)
class Scheduling:
    """Per-process scheduling of a soak: ``SCHED_FIFO`` priorities and CPU affinities by role
    (``PANDAHRC_RT_PRIORITY`` / ``PANDAHRC_CPUS`` in that process's environment,
    :mod:`pandahrc.nodes.process_settings`) and the hardware's ``spin_margin``."""

    priorities: dict[str, int] = field(default_factory=dict)
    cpus: dict[str, str] = field(default_factory=dict)
    spin_margin: float | None = None

    def env(self, role: str) -> dict[str, str]:
        out = {}
        if role in self.priorities:
            out["PANDAHRC_RT_PRIORITY"] = str(self.priorities[role])
        if role in self.cpus:
            out["PANDAHRC_CPUS"] = self.cpus[role]
        return out

    def describe(self) -> dict[str, Any]:
        return {
            "rt_priority": dict(self.priorities),
            "rt_priority_environment": os.environ.get("PANDAHRC_RT_PRIORITY") or None,
            "cpus": dict(self.cpus),
            "spin_margin": self.spin_margin,
        }


def _role_value(text: str) -> tuple[str, str]:
    role, sep, value = text.partition("=")
    if not sep or role not in ROLES or not value:
        raise argparse.ArgumentTypeError(
            f"must be ROLE=VALUE with ROLE one of {', '.join(ROLES)}, got {text!r}"
        )
    return role, value


def role_priority(text: str) -> tuple[str, int]:
    """``ROLE=N``, N a SCHED_FIFO priority 1-99."""
    role, value = _role_value(text)
    try:
        priority = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{role}: priority must be an integer 1-99, got {value!r}") from None
    if not 1 <= priority <= 99:
        raise argparse.ArgumentTypeError(f"{role}: priority must be 1-99, got {priority}")
    return role, priority


def role_cpus(text: str) -> tuple[str, str]:
    """``ROLE=CPUS``, CPUS comma-separated indices of this machine's CPUs."""
    role, value = _role_value(text)
    try:
        cpus = [int(c) for c in value.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{role}: CPUs must be indices like 0 or 0,1, got {value!r}"
        ) from None
    count = os.cpu_count() or 1
    if any(not 0 <= c < count for c in cpus):
        raise argparse.ArgumentTypeError(f"{role}: this machine has CPUs 0..{count - 1}, got {value!r}")
    return role, value


@dataclass
class Proc:
    """One child process and its samples ``(monotonic time, RSS [MB], CPU time [s])`` since it
    started."""

    role: str
    command: list[str]
    log: Path
    popen: subprocess.Popen[bytes] | None = None
    started: float = 0.0
    incarnation: int = 0
    samples: list[tuple[float, float, float]] = field(default_factory=list)
    env: dict[str, str] = field(default_factory=dict)  # added to the environment (scheduling)
    ready: float = math.inf  # when this incarnation was seen doing its job (robot moving, bag growing)
    growth_before: float = 0.0  # growth of earlier incarnations (after their warm-up) [MB]
    starts: list[float] = field(default_factory=list)  # when each incarnation was started

    def start(self, warmup_s: float) -> None:
        if self.popen is not None:
            self.growth_before += self.growth(warmup_s)
        self.ready = math.inf
        self.incarnation += 1
        with open(self.log, "ab") as out:
            out.write(f"--- start {self.incarnation} ---\n".encode())
            out.flush()
            env = {**os.environ, **self.env} if self.env else None
            self.popen = subprocess.Popen(self.command, stdout=out, stderr=subprocess.STDOUT, env=env)
        self.started = time.monotonic()
        self.starts.append(self.started)
        self.samples = []

    def sample(self) -> None:
        if self.popen is not None and self.popen.poll() is None:
            mb, cpu = rss_mb(self.popen.pid), cpu_seconds(self.popen.pid)
            if mb is not None and cpu is not None:
                self.samples.append((time.monotonic(), mb, cpu))

    def growth(self, warmup_s: float) -> float:
        """RSS growth of this incarnation from the end of its warm-up (``warmup_s`` after it was
        seen doing its job) to its last sample [MB]."""
        after = [mb for t, mb, _cpu in self.samples if t >= self.ready + warmup_s]
        return after[-1] - after[0] if len(after) >= 2 else 0.0

    def cpu_percent(self, warmup_s: float) -> float | None:
        """CPU use of this incarnation after its warm-up [% of one core] (None without samples)."""
        after = [(t, cpu) for t, _mb, cpu in self.samples if t >= self.ready + warmup_s]
        if len(after) < 2 or after[-1][0] <= after[0][0]:
            return None
        return 100.0 * (after[-1][1] - after[0][1]) / (after[-1][0] - after[0][0])

    def kill(self) -> None:
        if self.popen is not None and self.popen.poll() is None:
            self.popen.send_signal(signal.SIGKILL)
            self.popen.wait(timeout=10)

    def stop(self) -> None:
        if self.popen is None or self.popen.poll() is not None:
            return
        self.popen.send_signal(signal.SIGINT)
        try:
            self.popen.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            self.popen.wait(timeout=10)


def recorder_command(bag: Path, restart: bool, rejoin: str) -> list[str]:
    """The recorder of the counter into ``bag``; a restart (the robot moving) joins over UDP only
    with ``rejoin`` ``"udp"``, as the first one otherwise."""
    command = [sys.executable, "-m", "pandahrc.cli.main", "bag", "record", "-o", str(bag), COUNTER_TOPIC]
    return command + (["--no-shared-memory"] if restart and rejoin == "udp" else [])


def udp_only_environment(workdir: Path) -> dict[str, str]:
    """The environment of a process that joins over UDP on 127.0.0.1 only: the shipped profile
    without shared memory (:func:`pandahrc.ros.environment.udp_only_profile`) as a profile of the
    run's own, which the process keeps as given, with the discovery range the shipped profile
    asks for (``SYSTEM_DEFAULT``: the profile discovers on 127.0.0.1 only)."""
    from pandahrc.ros.environment import udp_only_profile

    path = workdir / "fastdds_udp_only.xml"
    if not path.is_file():
        path.write_text(udp_only_profile().read_text())
    return {"FASTRTPS_DEFAULT_PROFILES_FILE": str(path), "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}


def joining_windows(
    starts: list[tuple[float, str]], joins: list[tuple[float, str]]
) -> list[tuple[float, float, str]]:
    """``(from, to, role)`` of every process start: from the start until :data:`JOIN_WINDOW_S`
    after the last node seen joining before the next start (after the start itself without one).

    ``starts`` are ``(time, role)`` and ``joins`` ``(time, node)``, in one clock.
    """
    ordered = sorted(starts)
    out = []
    for i, (t_start, role) in enumerate(ordered):
        t_next = ordered[i + 1][0] if i + 1 < len(ordered) else math.inf
        seen = [t for t, _node in joins if t_start <= t < t_next]
        out.append((t_start, max(seen, default=t_start) + JOIN_WINDOW_S, role))
    return out


TIMELINE_BIN_S = 10.0
"""Width of one bin of the ``success_timeline`` [s wall]."""


def success_timeline(
    samples: list[tuple[float, int, int, int]],
    in_fault: Callable[[float], bool],
    t0: float,
    bin_s: float = TIMELINE_BIN_S,
) -> list[dict[str, Any]]:
    """The success rate in bins of ``bin_s`` from ``t0``: for each bin that has stepped cycles,
    ``t`` (its start from ``t0``), ``cycles``, ``success_rate`` (fresh / stepped), ``skipped`` and
    ``in_fault`` (a sample pair of the bin lies in a fault's window), so a run shows where its
    cycles went stale.

    ``samples`` are the hardware's ``(time, cycles, fresh cycles, cycles skipped)`` counters in
    time order; a pair of samples counts in the bin of its first sample, a counter reset (a
    restarted hardware) not at all.
    """
    bins: dict[int, list[Any]] = {}
    for (ta, ca, fa, sa), (tb, cb, fb, sb) in zip(samples, samples[1:], strict=False):
        if cb < ca:
            continue
        entry = bins.setdefault(math.floor((ta - t0) / bin_s), [0, 0, 0, False])
        entry[0] += cb - ca
        entry[1] += fb - fa
        entry[2] += max(0, sb - sa)
        entry[3] = entry[3] or in_fault(ta) or in_fault(tb)
    return [
        {
            "t": round(k * bin_s, 3),
            "cycles": c,
            "success_rate": round(f / c, 5),
            "skipped": sk,
            "in_fault": fault,
        }
        for k, (c, f, sk, fault) in sorted(bins.items())
        if c > 0
    ]


def joined_nodes(before: Counter[str], now: Counter[str]) -> list[str]:
    """The nodes listed more often ``now`` than ``before``: a node that restarted joins again
    while the one it replaces is still listed (until its lease runs out)."""
    return sorted(name for name, count in now.items() if count > before[name])


class Monitor:
    """This process's ROS side: status, the counter, recovery and parameter clients, bad commands."""

    def __init__(self, sample_every: int) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticStatus
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter_client import AsyncParameterClient
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Int64
        from std_srvs.srv import SetBool, Trigger

        from pandahrc.ros import topics

        self.node = rclpy.create_node(f"pandahrc_soak_{os.getpid()}")
        self.lock = threading.Lock()
        self.mode = ""
        self.errors = ""
        self.rejected = 0
        self.status_count = 0
        self.sample_every = sample_every
        # (time, cycles, fresh cycles, cycles the simulator skipped because it came late), ~10 Hz
        self.samples: list[tuple[float, int, int, int]] = []
        self.reflexes: list[dict[str, Any]] = []
        self.published = 0
        self.joins: list[tuple[float, str]] = []  # (time, node) of every node that joined
        self._nodes: Counter[str] = Counter()
        # when a new publisher of the controller's command topic was seen: a restarted controller
        # even when the lease of a killed one ran out in the same look (its name's count unchanged)
        self.controller_publishers: list[float] = []
        self._controller_gids: set[tuple[int, ...]] = set()
        self.node.create_subscription(DiagnosticStatus, topics.HARDWARE_STATUS, self._on_status, 100)
        counter_qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.counter_pub = self.node.create_publisher(Int64, COUNTER_TOPIC, counter_qos)
        self._counter_msg = Int64()
        self.command_pub = self.node.create_publisher(JointState, topics.TORQUE_COMMAND, 10)
        self.recovery = self.node.create_client(Trigger, topics.ERROR_RECOVERY)
        self.trigger_request = Trigger.Request
        self.pause = self.node.create_client(SetBool, topics.PAUSE)
        self.resume_request = SetBool.Request(data=False)
        self.params = {
            name: AsyncParameterClient(self.node, name)
            for name in ("/cartesian_impedance_controller", "/contact_classifier", "/cbf_safety_filter")
        }
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()
        # the counter runs on its own thread: on the wait-set executor each timer tick costs a
        # turn, ~8 % of a core at 200 Hz, which the nodes under test are short of
        self._counter_thread = threading.Thread(target=self._count, daemon=True)
        self._counter_thread.start()

    def _spin(self) -> None:
        next_look = time.monotonic()
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.02)
            if time.monotonic() >= next_look:
                next_look = time.monotonic() + GRAPH_PERIOD_S
                self._look_at_graph()

    def _look_at_graph(self) -> None:
        """Note every node that joined since the last look (a restarted node has the name of the
        one it replaces, which may still be listed: nodes are counted per name)."""
        nodes = Counter(f"{ns.rstrip('/')}/{name}" for name, ns in self.node.get_node_names_and_namespaces())
        gids = {tuple(info.endpoint_gid) for info in self.node.get_publishers_info_by_topic(CONTROLLER_TOPIC)}
        now = time.monotonic()
        with self.lock:
            self.joins += [(now, name) for name in joined_nodes(self._nodes, nodes)]
            self._nodes = nodes
            if gids - self._controller_gids:
                self.controller_publishers.append(now)
            self._controller_gids = gids

    def seen_joins(self) -> list[tuple[float, str]]:
        """``(time, node)`` of every join: each node listed once more, and the controller at each
        new publisher of its command topic (which can be seen before its name, or without it)."""
        with self.lock:
            return sorted(self.joins + [(t, CONTROLLER_NODE) for t in self.controller_publishers])

    def controller_joined_since(self, t: float) -> float | None:
        """When a controller was first seen joining at or after ``t`` (monotonic time), None before."""
        return min(
            (tj for tj, name in self.seen_joins() if name == CONTROLLER_NODE and tj >= t), default=None
        )

    def last_join(self) -> float | None:
        """When the newest node joined (monotonic time), None before any."""
        joins = self.seen_joins()
        return joins[-1][0] if joins else None

    def join_before(self, t: float) -> tuple[float, str] | None:
        """The newest join at or before ``t`` within :data:`JOIN_WINDOW_S` (seconds before, node)."""
        before = [(t - tj, name) for tj, name in self.seen_joins() if 0.0 <= t - tj <= JOIN_WINDOW_S]
        return min(before) if before else None

    def _count(self) -> None:
        period = 1.0 / COUNTER_HZ
        next_t = time.monotonic()
        while not self._stop.is_set():
            next_t += period
            delay = next_t - time.monotonic()
            if delay > 0.0:
                time.sleep(delay)
            else:
                next_t = time.monotonic()  # behind: go on from now, never in a burst
            self._publish_counter()

    def _on_status(self, msg: Any) -> None:
        values = {kv.key: kv.value for kv in msg.values}
        now = time.monotonic()
        with self.lock:
            mode = values.get("robot_mode", "")
            if mode == "reflex" and self.mode != "reflex":
                self.reflexes.append({"t": now, "errors": values.get("current_errors", "")})
            self.mode, self.errors = mode, values.get("current_errors", "")
            self.rejected = int(values.get("rejected_commands", "0"))
            self.status_count += 1
            if "cycles" in values and self.status_count % self.sample_every == 0:
                skipped = int(values.get("cycles_skipped", "0"))
                self.samples.append((now, int(values["cycles"]), int(values["fresh_cycles"]), skipped))

    def _publish_counter(self) -> None:
        self._counter_msg.data = self.published
        self.counter_pub.publish(self._counter_msg)
        self.published += 1

    def state(self) -> tuple[str, int, int]:
        with self.lock:
            return self.mode, self.rejected, len(self.reflexes)

    def wait(self, condition: Callable[[], bool], timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if condition():
                return True
            time.sleep(0.01)
        return condition()

    def result(self, future: Any, timeout: float) -> Any:
        return future.result() if self.wait(future.done, timeout) else None

    def listed(self) -> set[str]:
        """The nodes in the domain at the last look."""
        with self.lock:
            return set(self._nodes)

    def resume(self) -> bool:
        """``/hardware/pause`` with ``data: false``; True when the hardware runs."""
        if not self.pause.wait_for_service(timeout_sec=10.0):
            return False
        response = self.result(self.pause.call_async(self.resume_request), 10.0)
        return bool(response is not None and response.success)

    def recover(self) -> bool:
        """One ``/hardware/error_recovery`` call; True when the hardware cleared its errors."""
        if not self.recovery.wait_for_service(timeout_sec=5.0):
            return False
        response = self.result(self.recovery.call_async(self.trigger_request()), 10.0)
        return bool(response is not None and response.success)

    def bad_command(self, effort: list[float]) -> None:
        from sensor_msgs.msg import JointState

        self.command_pub.publish(JointState(effort=effort))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self._counter_thread.join(timeout=5)
        self.executor.remove_node(self.node)
        self.node.destroy_node()


class Soak:
    """The processes, the monitor and the fault schedule of one soak run."""

    def __init__(
        self,
        duration_s: float,
        warmup_s: float,
        fault_period_s: float,
        workdir: Path,
        speed_factor: float,
        scheduling: Scheduling | None = None,
        compose_filter: bool = False,
        classifier_poll_period: float = CLASSIFIER_POLL_PERIOD,
        filter_poll_state: bool = True,
        recorder_rejoin: str = "udp",
        controller_rejoin: str = "udp",
    ) -> None:
        self.duration_s, self.warmup_s, self.fault_period_s = duration_s, warmup_s, fault_period_s
        self.recorder_rejoin, self.controller_rejoin = recorder_rejoin, controller_rejoin
        self.workdir, self.speed_factor = workdir, speed_factor
        self.scheduling = scheduling or Scheduling()
        self.compose_filter = compose_filter
        self.classifier_poll_period = classifier_poll_period
        self.filter_poll_state = filter_poll_state
        launch = (
            composed_launch_file(workdir / "controller_filter.launch.yaml", filter_poll_state)
            if compose_filter
            else None
        )
        commands = process_commands(
            speed_factor, self.scheduling.spin_margin, launch, classifier_poll_period, filter_poll_state
        )
        self.procs = {
            role: Proc(role, command, workdir / f"{role}.log", env=self.scheduling.env(role))
            for role, command in commands.items()
        }
        self.recorder_bags: list[Path] = []
        self.procs["recorder"] = Proc(
            "recorder", [], workdir / "recorder.log", env=self.scheduling.env("recorder")
        )
        self.faults: list[dict[str, Any]] = []
        self.monitor: Monitor | None = None
        self.t0 = 0.0
        self.own_cpu: list[tuple[float, float]] = []  # this process: (monotonic time, CPU time [s])

    # -- processes ------------------------------------------------------------------------------
    def _start_recorder(self) -> Path:
        bag = self.workdir / f"bag_{len(self.recorder_bags)}"
        rec = self.procs["recorder"]
        rec.command = recorder_command(bag, restart=bool(self.recorder_bags), rejoin=self.recorder_rejoin)
        rec.start(self.warmup_s)
        self.recorder_bags.append(bag)
        return bag

    def start(self) -> None:
        import rclpy

        rclpy.init(args=[])
        self.monitor = Monitor(sample_every=max(1, int(10 * self.speed_factor)))  # status: 100 Hz simulated
        for role in ("controller", "classifier", "filter"):
            if role in self.procs:
                self.procs[role].start(self.warmup_s)
        # the recorder before the hardware too; the hardware starts paused and is resumed once
        # every node joined (resume_when_joined): a node joining once the robot moves can hold the
        # chain's writes for a third of a second (JOIN_WINDOW_S)
        self._start_recorder()
        time.sleep(2.0)
        self.procs["hardware"].start(self.warmup_s)
        self.t0 = time.monotonic()

    def stop(self) -> None:
        import rclpy

        for proc in self.procs.values():
            proc.stop()
        if self.monitor is not None:
            self.monitor.close()
        rclpy.try_shutdown()

    def sample(self) -> None:
        for proc in self.procs.values():
            proc.sample()
        self.own_cpu.append((time.monotonic(), time.process_time()))

    def exited(self) -> list[str]:
        return [r for r, p in self.procs.items() if p.popen is not None and p.popen.poll() is not None]

    # -- waiting ------------------------------------------------------------------------------------
    def idle(self, seconds: float, tick: Callable[[], None]) -> None:
        """Sample memory and tick the progress bar for ``seconds``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.sample()
            tick()
            self._recover_unexpected()
            time.sleep(min(1.0, max(0.0, end - time.monotonic())))

    def wait_moving(self, timeout: float, recover: bool) -> float | None:
        """Until the robot moves (calling error recovery while it is in a reflex, with ``recover``);
        the time it was seen moving, or None."""
        assert self.monitor is not None
        end = time.monotonic() + timeout
        last_call = 0.0
        while time.monotonic() < end:
            mode = self.monitor.state()[0]
            if mode == "move":
                return time.monotonic()
            if mode == "reflex" and recover and time.monotonic() - last_call > 1.0:
                last_call = time.monotonic()
                self.monitor.recover()
            self.sample()
            time.sleep(0.01)
        return None

    # -- faults -----------------------------------------------------------------------------------
    def controller_kill(self) -> dict[str, Any]:
        assert self.monitor is not None
        m = self.monitor
        reflexes_before = m.state()[2]
        t0 = time.monotonic()
        self.procs["controller"].kill()
        detected = m.wait(lambda: m.state()[2] > reflexes_before, 10.0)
        # as this process saw it (its status subscription on a loaded machine), not the hardware's
        # own latch time (20 cycles), which its log has
        seen_s = (m.reflexes[-1]["t"] - t0) if detected else None
        errors = m.reflexes[-1]["errors"] if detected else ""
        controller = self.procs["controller"]
        if self.controller_rejoin == "udp":
            controller.env = {**controller.env, **udp_only_environment(self.workdir)}
        controller.start(self.warmup_s)
        # recovery once the new controller has joined and SETTLE_S passed: the hold a join can
        # cause falls while the robot stands in its reflex, as an operator restarts a controller and
        # then recovers the robot
        m.wait(lambda: m.controller_joined_since(controller.started) is not None, JOIN_TIMEOUT_S)
        t_joined = m.controller_joined_since(controller.started)
        self._after_joins()
        moving = self.wait_moving(RECOVER_TIMEOUT_S, recover=True)
        controller.ready = moving or math.inf
        return {
            "detected": detected,
            "reflex_seen_s": seen_s,
            "errors": errors,
            "joined_s": None if t_joined is None else round(t_joined - controller.started, 3),
            "recovered": bool(detected and moving is not None and "communication_constraints" in errors),
            "t_end": moving,
            "time_to_recover_s": (moving - t0) if moving is not None else None,
            "expected_reflexes": m.state()[2] - reflexes_before,
        }

    def bad_commands(self) -> dict[str, Any]:
        assert self.monitor is not None
        m = self.monitor
        _mode, rejected_before, reflexes_before = m.state()
        t0 = time.monotonic()
        for i in range(20):
            m.bad_command([math.nan] * 7 if i % 2 == 0 else [0.0] * 6)
            time.sleep(BURST_GAP_S)
        refused = m.wait(lambda: m.state()[1] >= rejected_before + 20, 10.0)
        t_seen = time.monotonic()
        time.sleep(0.5)  # a reflex would follow within the watchdog's cycles
        mode, rejected, reflexes = m.state()
        return {
            "detected": refused,
            "refused": rejected - rejected_before,
            "recovered": bool(refused and reflexes == reflexes_before and mode == "move"),
            "t_end": t_seen,
            "time_to_recover_s": t_seen - t0 if refused else None,
        }

    def parameter_storm(self) -> dict[str, Any]:
        from rclpy.parameter import Parameter

        assert self.monitor is not None
        m = self.monitor
        reflexes_before = m.state()[2]
        names = {
            "/cartesian_impedance_controller": "translational_stiffness",
            "/contact_classifier": "gamma",
            "/cbf_safety_filter": "stiffness",
        }
        harmful = {
            "/cartesian_impedance_controller": [
                Parameter("translational_stiffness", value=1e12),
                Parameter("translational_stiffness", value=math.nan),
                Parameter("q_nullspace", value=[1e12] * 7),
            ],
            "/contact_classifier": [Parameter("N", value=100000), Parameter("gamma", value=math.nan)],
            "/cbf_safety_filter": [Parameter("stiffness", value=[1e12] * 6)],
        }
        t0 = time.monotonic()
        before: dict[str, Any] = {}
        for node, name in names.items():
            reply = m.result(m.params[node].get_parameters([name]), 10.0)
            if reply is None or not reply.values:
                return {"detected": False, "recovered": False, "t_end": None, "why": f"{node} did not answer"}
            from rclpy.parameter import parameter_value_to_python

            before[node] = parameter_value_to_python(reply.values[0])
        # rounds of one request per node and one harmful one: a service keeps only its last 10
        # requests (the default service QoS), so a storm of more at once would lose some
        bad = [(node, p) for node, ps in harmful.items() for p in ps]
        answers: list[tuple[bool, Any]] = []
        for round_ in range(STORM_ROUNDS):
            sent = [
                (True, m.params[n].set_parameters([Parameter(name, value=before[n])]))
                for n, name in names.items()
            ]
            node, p = bad[round_ % len(bad)]
            sent.append((False, m.params[node].set_parameters([p])))
            answers += [(ok, m.result(f, 30.0)) for ok, f in sent]
        answered = all(a is not None for _ok, a in answers)
        as_expected = answered and all(
            a.results[0].successful == ok for ok, a in answers if a is not None and a.results
        )
        unchanged = True
        for node, name in names.items():
            reply = m.result(m.params[node].get_parameters([name]), 10.0)
            from rclpy.parameter import parameter_value_to_python

            value = parameter_value_to_python(reply.values[0]) if reply is not None else None
            unchanged &= value is not None and list(_flat(value)) == list(_flat(before[node]))
        t_done = time.monotonic()
        mode, _rejected, reflexes = m.state()
        return {
            "detected": answered,
            "requests": len(answers),
            "harmful_refused": sum(
                1 for ok, a in answers if not ok and a is not None and not a.results[0].successful
            ),
            "harmful_sent": sum(1 for ok, _a in answers if not ok),
            "recovered": bool(as_expected and unchanged and reflexes == reflexes_before and mode == "move"),
            "t_end": t_done,
            "time_to_recover_s": t_done - t0,
        }

    def recorder_kill(self) -> dict[str, Any]:
        from pandahrc.bags.errors import BagError
        from pandahrc.bags.reader import BagReader

        assert self.monitor is not None
        m = self.monitor
        bag = self.recorder_bags[-1]
        t0 = time.monotonic()
        published = m.published
        self.procs["recorder"].kill()
        values: list[int] = []
        readable = True
        try:
            from rclpy.serialization import deserialize_message
            from std_msgs.msg import Int64

            for raw in BagReader(bag).messages():
                values.append(int(deserialize_message(raw.data, Int64).data))
        except BagError:
            readable = False
        lost = (max(values) - min(values) + 1 - len(set(values))) if values else None
        new_bag = self._start_recorder()
        recording = m.wait(lambda: _bag_messages(new_bag) > 0, 60.0)
        t_done = time.monotonic()
        self.procs["recorder"].ready = t_done if recording else math.inf
        return {
            "detected": readable and bool(values),
            "messages_in_bag": len(values),
            "published_before_kill": published,
            "lost": lost,
            # the recorder is not in the control loop: a reflex meanwhile is counted as unexpected
            # (in the summary), not against the recorder
            "recovered": bool(readable and lost == 0 and recording),
            "t_end": t_done,
            "time_to_recover_s": t_done - t0 if recording else None,
        }

    # -- the run ------------------------------------------------------------------------------------
    def run(self, progress: bool) -> dict[str, Any]:
        assert self.monitor is not None
        bar = _bar(self.duration_s, progress)
        done = {"s": 0}

        def tick() -> None:
            elapsed = int(min(self.duration_s, time.monotonic() - self.t0))
            if bar is not None and elapsed > done["s"]:
                bar.update(elapsed - done["s"])
                done["s"] = elapsed
                recovered = sum(f["recovered"] for f in self.faults)
                bar.set_postfix_str(f"faults {recovered}/{len(self.faults)}")

        if not self.resume_when_joined():
            raise RuntimeError(
                f"the nodes never joined or the hardware never resumed: see the logs in {self.workdir}"
            )
        started = self.wait_moving(180.0, recover=True)  # a reflex before this is unexpected too
        if started is None:
            raise RuntimeError(f"the robot never moved: see the logs in {self.workdir}")
        self.t0 = started
        for proc in self.procs.values():
            proc.ready = started
        self.idle(self.warmup_s, tick)
        kind = 0
        next_fault = time.monotonic()
        while time.monotonic() - self.t0 < self.duration_s:
            if time.monotonic() < next_fault:
                self.idle(min(1.0, next_fault - time.monotonic()), tick)
                continue
            # each fault starts from a moving robot, the join window of the last restart passed (a
            # reflex a join causes is not the next fault's)
            self._after_joins()
            self._recover_unexpected()
            name = FAULT_KINDS[kind % len(FAULT_KINDS)]
            kind += 1
            t_inject = time.monotonic()
            entry: dict[str, Any] = {"kind": name, "t": t_inject - self.t0}
            entry.update(getattr(self, name)())
            entry["t_end"] = (entry.get("t_end") or time.monotonic()) - self.t0
            self.faults.append(entry)
            tick()
            next_fault = t_inject + self.fault_period_s
        if bar is not None:
            bar.close()
        return self.summary()

    def resume_when_joined(self) -> bool:
        """Resume the hardware (started paused) once every node is listed in the domain and
        :data:`SETTLE_S` passed; False if they were not listed within 120 s or it did not resume."""
        assert self.monitor is not None
        m = self.monitor
        if not m.wait(lambda: m.listed() >= EXPECTED_NODES, 120.0):
            return False
        self._after_joins()
        return m.resume()

    def _after_joins(self) -> None:
        """Until :data:`SETTLE_S` has passed since the newest node joined and since the newest
        process start (its nodes may not be seen yet)."""
        assert self.monitor is not None
        last_start = max(t for p in self.procs.values() for t in p.starts)
        while True:
            last = max(self.monitor.last_join() or -math.inf, last_start)
            if time.monotonic() - last >= SETTLE_S:
                return
            time.sleep(0.05)

    def _recover_unexpected(self) -> None:
        """A reflex between faults is unexpected: counted (in the summary), and recovered so the
        soak goes on."""
        assert self.monitor is not None
        if self.monitor.state()[0] == "reflex":
            self.wait_moving(RECOVER_TIMEOUT_S, recover=True)

    def cpu_percent(self) -> dict[str, float | None]:
        """CPU use after warm-up per process and of this one (``soak``) [% of one core]."""
        out: dict[str, float | None] = {}
        for role, proc in self.procs.items():
            value = proc.cpu_percent(self.warmup_s)
            out[role] = None if value is None else round(value, 1)
        own = [(t, c) for t, c in self.own_cpu if t - self.t0 >= self.warmup_s]
        ok = len(own) >= 2 and own[-1][0] > own[0][0]
        out["soak"] = round(100.0 * (own[-1][1] - own[0][1]) / (own[-1][0] - own[0][0]), 1) if ok else None
        return out

    def summary(self) -> dict[str, Any]:
        assert self.monitor is not None
        m = self.monitor
        windows = [(f["t"] - WINDOW_BEFORE_S, f["t_end"] + WINDOW_AFTER_S) for f in self.faults]

        def in_fault(t: float) -> bool:
            return any(a <= t - self.t0 <= b for a, b in windows)

        expected_windows = [(f["t"], f["t_end"]) for f in self.faults if f["kind"] == "controller_kill"]
        starts = [(t, role) for role, p in self.procs.items() for t in p.starts]
        with m.lock:
            joins = list(m.joins)
        joining = joining_windows(starts, m.seen_joins())
        reflexes = []
        for r in m.reflexes:
            t = r["t"] - self.t0
            join = m.join_before(r["t"])
            start = max(((a, role) for a, b, role in joining if a <= r["t"] <= b), default=None)
            reflexes.append(
                {
                    "t": t,
                    "errors": r["errors"],
                    "injected": any(a <= t <= b for a, b in expected_windows),
                    "after_join_s": None if join is None else round(join[0], 3),
                    "joined": None if join is None else join[1],
                    # a process started and its nodes not yet joined, or joined JOIN_WINDOW_S ago
                    "after_start_s": None if start is None else round(r["t"] - start[0], 3),
                    "started": None if start is None else start[1],
                }
            )
        cycles = fresh = skipped = 0
        samples = [s for s in m.samples if s[0] - self.t0 >= self.warmup_s]
        for (ta, ca, fa, sa), (tb, cb, fb, sb) in zip(samples, samples[1:], strict=False):
            if not in_fault(ta) and not in_fault(tb) and cb >= ca:
                cycles += cb - ca
                fresh += fb - fa
                skipped += max(0, sb - sa)
        by_kind: dict[str, list[float]] = {}
        for f in self.faults:
            if f.get("time_to_recover_s") is not None:
                by_kind.setdefault(f["kind"], []).append(round(float(f["time_to_recover_s"]), 4))
        growth = {role: round(p.growth_before + p.growth(self.warmup_s), 3) for role, p in self.procs.items()}
        lost = [f["lost"] for f in self.faults if f["kind"] == "recorder_kill"]
        return {
            "duration_s": round(time.monotonic() - self.t0, 3),
            "warmup_s": self.warmup_s,
            "fault_period_s": self.fault_period_s,
            "speed_factor": self.speed_factor,
            "scheduling": self.scheduling.describe(),
            "layout": "controller+filter composed" if self.compose_filter else "one process per node",
            "classifier_poll_period": self.classifier_poll_period,
            "filter_poll_state": self.filter_poll_state,
            "recorder_rejoin": self.recorder_rejoin,
            "controller_rejoin": self.controller_rejoin,
            "rss_growth_mb": round(sum(growth.values()), 3),
            "rss_growth_mb_by_process": growth,
            "rss_mb_end": {r: (p.samples[-1][1] if p.samples else None) for r, p in self.procs.items()},
            "cpu_percent_by_process": self.cpu_percent(),
            "faults_injected": len(self.faults),
            "faults_recovered": sum(bool(f["recovered"]) for f in self.faults),
            "faults_by_kind": {k: sum(f["kind"] == k for f in self.faults) for k in FAULT_KINDS},
            "unexpected_reflexes": sum(not r["injected"] for r in reflexes),
            "unexpected_reflexes_after_a_join": sum(
                not r["injected"] and (r["after_join_s"] is not None or r["after_start_s"] is not None)
                for r in reflexes
            ),
            "nodes_joined": len(m.joins),
            "joins": [{"t": round(t - self.t0, 3), "node": name} for t, name in joins],
            "starts": [{"t": round(t - self.t0, 3), "role": role} for t, role in sorted(starts)],
            "reflexes": reflexes,
            "success_rate_outside_faults": fresh / cycles if cycles else None,
            "cycles_outside_faults": cycles,
            # cycles the hardware process came too late to run (simulated time fell behind)
            "cycles_skipped_outside_faults": skipped,
            # after warm-up, every TIMELINE_BIN_S, the faults' bins flagged
            "success_timeline": success_timeline(samples, in_fault, self.t0),
            "commands_refused": m.state()[1],
            "bag_messages_lost": sum(x for x in lost if x is not None) if lost else 0,
            "bag_messages_lost_unknown": sum(x is None for x in lost),
            "time_to_recover_s": {k: {"max": max(v), "all": v} for k, v in by_kind.items()},
            "faults": [{k: _rounded(v) for k, v in f.items()} for f in self.faults],
            "process_exits": [r for r in self.exited() if r != "recorder"],
            "logs": str(self.workdir),
        }


def _flat(value: Any) -> list[Any]:
    return list(value) if isinstance(value, (list, tuple)) or hasattr(value, "tolist") else [value]


def _rounded(v: Any) -> Any:
    return round(v, 4) if isinstance(v, float) else v


def _bag_messages(bag: Path) -> int:
    """Messages in the complete chunks of a bag that is being written (0 before the first)."""
    from pandahrc.bags.errors import BagError
    from pandahrc.bags.info import bag_info

    if not any(bag.glob("*.mcap")):
        return 0
    try:
        return bag_info(bag).message_count
    except BagError:
        return 0


def _bar(total: float, progress: bool) -> Any:
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=int(total), desc="soak", unit="s", leave=False)


def soak(
    minutes: float,
    warmup_s: float | None = None,
    fault_period_s: float = 60.0,
    speed_factor: float = 1.0,
    progress: bool = True,
    scheduling: Scheduling | None = None,
    compose_filter: bool = False,
    classifier_poll_period: float = CLASSIFIER_POLL_PERIOD,
    filter_poll_state: bool = True,
    recorder_rejoin: str = "udp",
    controller_rejoin: str = "udp",
) -> dict[str, Any]:
    """Run the soak for ``minutes`` (after the robot first moves); the JSON-ready results."""
    duration = minutes * 60.0
    warmup = min(120.0, max(10.0, 0.1 * duration)) if warmup_s is None else warmup_s
    workdir = Path(tempfile.mkdtemp(prefix="pandahrc_soak_"))
    steal = CpuSteal()
    results: dict[str, Any] = {"machine": machine_info(), "minutes": minutes}
    run = Soak(
        duration,
        warmup,
        fault_period_s,
        workdir,
        speed_factor,
        scheduling,
        compose_filter,
        classifier_poll_period,
        filter_poll_state,
        recorder_rejoin,
        controller_rejoin,
    )
    sampler = StealSampler().start()
    try:
        run.start()
        results.update(run.run(progress))
    finally:
        run.stop()
        sampler.stop()
    finish_machine_info(results["machine"], steal)
    results["machine"].update(sampler.summary())
    for bag in run.recorder_bags:  # the bags were read back; the logs stay for a look
        shutil.rmtree(bag, ignore_errors=True)
    return results


def handler(args: argparse.Namespace) -> int:
    from pandahrc.ros.environment import configure_dds_environment

    configure_dds_environment()
    scheduling = Scheduling(dict(args.rt_priority or []), dict(args.cpus or []), args.spin_margin)
    if args.compose_filter and ("filter" in scheduling.priorities or "filter" in scheduling.cpus):
        raise CliError(
            "with --compose-filter the filter runs in the controller's process: "
            "give its scheduling as controller=..."
        )
    results = soak(
        args.minutes,
        args.warmup,
        args.fault_period,
        args.speed_factor,
        progress=not args.no_progress,
        scheduling=scheduling,
        compose_filter=args.compose_filter,
        classifier_poll_period=args.classifier_poll_period,
        filter_poll_state=args.filter_poll_state == "true",
        recorder_rejoin=args.recorder_rejoin,
        controller_rejoin=args.controller_rejoin,
    )
    text = json.dumps(results, indent=2, default=float)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")
    return 0


def speed_factor(text: str) -> float:
    """The hardware node's ``speed_factor`` range, 0.1-10."""
    value = positive_float(text)
    if not 0.1 <= value <= 10.0:
        raise argparse.ArgumentTypeError(f"must be in [0.1, 10], got {text}")
    return value


def poll_period(text: str) -> float:
    """The classifier's ``poll_period`` range, 0-0.1 s."""
    value = non_negative_float(text)
    if value > 0.1:
        raise argparse.ArgumentTypeError(f"must be in [0, 0.1], got {text}")
    return value


def register(bench_subparsers: Any) -> None:
    p = bench_subparsers.add_parser(
        "soak", help="realtime chain as processes under injected faults: memory, recoveries, success rate"
    )
    p.add_argument(
        "--minutes", type=positive_float, default=30.0, help="soak time after the robot first moves"
    )
    p.add_argument("--json", type=output_file, metavar="FILE")
    p.add_argument(
        "--fault-period", type=positive_float, default=60.0, help="seconds between fault injections [s]"
    )
    p.add_argument(
        "--warmup",
        type=non_negative_float,
        default=None,
        help="seconds before memory growth and the success rate count (default 10%% of the run, 10-120 s)",
    )
    p.add_argument(
        "--speed-factor",
        type=speed_factor,
        default=1.0,
        help="the hardware's simulated time per wall time, 0.1-10 (1: the robot's wall-clock 1 kHz; "
        "below 1 for a machine too loaded to run the chain at 1 kHz)",
    )
    p.add_argument(
        "--rt-priority",
        type=role_priority,
        action="append",
        metavar="ROLE=N",
        help=f"SCHED_FIFO priority 1-99 of one process ({', '.join(ROLES)}), repeatable; "
        "the others keep the environment's PANDAHRC_RT_PRIORITY",
    )
    p.add_argument(
        "--cpus",
        type=role_cpus,
        action="append",
        metavar="ROLE=CPUS",
        help="CPU affinity of one process, e.g. hardware=1, repeatable (PANDAHRC_CPUS)",
    )
    p.add_argument(
        "--spin-margin",
        type=non_negative_float,
        default=None,
        help="the hardware node's spin_margin [s] (its default: 0, only wait; 0.001: poll the last ms)",
    )
    p.add_argument(
        "--classifier-poll-period",
        type=poll_period,
        default=CLASSIFIER_POLL_PERIOD,
        metavar="S",
        help=f"the classifier's poll_period [s], 0-0.1 (default {CLASSIFIER_POLL_PERIOD}; "
        "0: a step per message, as in lockstep)",
    )
    p.add_argument(
        "--filter-poll-state",
        choices=("true", "false"),
        default="true",
        help="the filter's poll_state (true, its default: joint states and external torques taken "
        "with the nominal; false: a callback per message)",
    )
    p.add_argument(
        "--recorder-rejoin",
        choices=("udp", "shared-memory"),
        default="udp",
        help="how a recorder restarted after its kill joins (udp, the default: bag record "
        "--no-shared-memory, holding no running node's writes; shared-memory: as the first one)",
    )
    p.add_argument(
        "--controller-rejoin",
        choices=("udp", "shared-memory"),
        default="udp",
        help="how a controller restarted after its kill joins (udp, the default: UDP on 127.0.0.1 "
        "only, as bag record --no-shared-memory; shared-memory: as the first one)",
    )
    p.add_argument(
        "--compose-filter",
        action="store_true",
        help="the controller and the filter in one process (pandahrc launch, composed; role controller)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=handler)
