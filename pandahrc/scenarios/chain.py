"""``kind: chain`` — the ROS-composed scenario: hardware node + controllers + scripted inputs.

All nodes run composed in this process on one EventsExecutor (the default 1 kHz layout):

- ``hardware_node`` with ``clock_mode`` = the run's mode, the scenario's ``scene`` and
  ``hardware`` parameters, ``max_sim_time`` = ``duration``;
- the nodes listed under ``nodes:`` (``{type, name, parameters, remap}``);
- a :class:`ScriptedWrench` node when the scenario has a ``script:`` of timed wrenches; it
  answers every state, and the hardware waits for it (``wait_for_applied_wrench``), so the
  run stays deterministic in lockstep;
- a :class:`~pandahrc.scenarios.probe.Probe` recording the topics the metrics need, and the
  MCAP recorder when ``--record`` is given.

The hardware starts stepping only once every subscriber has matched its publishers.
"""

from __future__ import annotations

import contextlib
import dataclasses
import gc
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import rclpy
import yaml
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from pandahrc.nodes.composition import make_executor, ros_args_for, spin_paced
from pandahrc.nodes.hardware_node import HardwareNode
from pandahrc.nodes.registry import node_class
from pandahrc.plant.simulated_panda import CommandRejected
from pandahrc.ros import topics
from pandahrc.ros.codecs import JointStateCodec, JointStateSample, WrenchStampedCodec
from pandahrc.ros.environment import configure_dds_environment
from pandahrc.ros.transport import STATE_QOS, Outlet, subscribe
from pandahrc.scenarios.context import ScenarioContext, ScenarioOutcome
from pandahrc.scenarios.loader import ScenarioError
from pandahrc.scenarios.probe import Probe
from pandahrc.scenarios.registry import metrics_function


@dataclass(frozen=True)
class WrenchEvent:
    """A wrench on ``body`` from ``start`` to ``end`` [s], ramped in/out over ``ramp`` [s]."""

    start: float
    end: float
    body: str
    force: tuple[float, float, float]
    torque: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ramp: float = 0.0

    @classmethod
    def from_mapping(cls, spec: dict[str, Any]) -> WrenchEvent:
        start = float(spec["t"])
        end = start + float(spec["duration"])
        if end <= start:
            raise ValueError(f"script event at t={start}: duration must be > 0")
        return cls(
            start=start,
            end=end,
            body=str(spec.get("body", "panda_hand")),
            force=tuple(float(v) for v in spec.get("force", (0, 0, 0))),  # type: ignore[arg-type]
            torque=tuple(float(v) for v in spec.get("torque", (0, 0, 0))),  # type: ignore[arg-type]
            ramp=float(spec.get("ramp", 0.0)),
        )

    def scale(self, t: float) -> float:
        if t < self.start or t >= self.end:
            return 0.0
        if self.ramp <= 0:
            return 1.0
        return float(min(1.0, (t - self.start) / self.ramp, (self.end - t) / self.ramp))


def scripted_wrench(events: list[WrenchEvent], t: float) -> np.ndarray:
    """The sum of the events' wrenches at time ``t`` [s]: ``[force; torque]`` on their body."""
    w = np.zeros(6)
    for e in events:
        s = e.scale(t)
        if s:
            w[:3] += s * np.asarray(e.force)
            w[3:] += s * np.asarray(e.torque)
    return w


def script_body(events: list[WrenchEvent]) -> str:
    """The one body a script pushes (``ValueError`` for several)."""
    bodies = {e.body for e in events}
    if len(bodies) > 1:
        raise ValueError(f"a script pushes one body (one wrench message per state); got {sorted(bodies)}")
    return bodies.pop() if bodies else "panda_hand"


class ScriptedWrench(Node):
    """Answers every joint state with the scripted wrench at that state's time (lockstep-ready)."""

    def __init__(self, events: list[WrenchEvent], fast: bool = True, **kwargs: Any) -> None:
        super().__init__("scripted_wrench", **kwargs)
        self.events = events
        body = script_body(events)
        self.pub = Outlet(self, WrenchStampedCodec(body), topics.APPLIED_WRENCH, STATE_QOS, fast)
        subscribe(self, JointStateCodec(7, 7, 7), topics.JOINT_STATES, self._on_state, STATE_QOS, fast)

    def _on_state(self, msg: JointStateSample) -> None:
        self.pub.publish(msg.stamp_ns, scripted_wrench(self.events, msg.stamp_ns * 1e-9))


#: what a chain run's summary says about the robot (from ``HardwareNode.run_stats``): its reflexes
#: and the fraction of cycles that had a fresh command
ROBOT_SUMMARY_KEYS = (
    "robot_mode",
    "ended_in_reflex",
    "reflex_errors",
    "reflexes",
    "recoveries",
    "reflex_events",
    "success_rate_overall",
)


def _parameters(values: dict[str, Any] | None) -> list[Parameter]:
    out = []
    for name, value in (values or {}).items():
        if isinstance(value, (list, tuple)):
            value = [float(v) for v in value] if any(isinstance(v, float) for v in value) else list(value)
        out.append(Parameter(name, value=value))
    return out


PROBE_TOPICS: dict[str, type] = {
    topics.JOINT_STATES: JointState,
    topics.CURRENT_POSE: PoseStamped,
    topics.EXTERNAL_WRENCH: WrenchStamped,
    topics.GT_APPLIED_WRENCH: WrenchStamped,
    topics.GT_CONTACT_WRENCH: WrenchStamped,
}


Collector = Callable[[dict[str, Node], Probe, HardwareNode], Any]


def run_chain(
    ctx: ScenarioContext,
    collect: Collector | None = None,
    prepare: Callable[[dict[str, Node]], None] | None = None,
    extra_nodes: Callable[[], list[Node]] | None = None,
    probe_topics: dict[str, type] | None = None,
) -> ScenarioOutcome:
    """Build the composed chain from ``ctx.spec``, run it for ``duration`` s, compute metrics.

    ``collect(nodes_by_name, probe, hardware)``, when given, is called after the run (before
    the nodes are destroyed); what it returns is in ``outcome.extra["collected"]`` (a composed
    scenario that post-processes its nodes' state, e.g. ``teach_session``); ``prepare(nodes_by_name)``
    is called once the nodes exist, before the first state (an experiment that taps a node's stage);
    ``extra_nodes()`` makes an experiment's own input nodes (each answers every state, e.g. a
    scripted person); ``probe_topics`` replaces :data:`PROBE_TOPICS`.
    """
    configure_dds_environment()
    spec = ctx.spec
    duration = float(spec.get("duration", 5.0))
    events = [WrenchEvent.from_mapping(e) for e in spec.get("script", []) or []]
    own_context = not rclpy.ok()
    if own_context:
        rclpy.init(args=[])
    nodes: list[Node] = []
    executor = make_executor()
    try:
        hw_params = dict(spec.get("hardware") or {})
        hw_params.update(
            clock_mode=ctx.mode,
            seed=int(ctx.seed),
            scene=yaml.safe_dump({"scene": spec.get("scene") or {}}),
            autostart=False,
            max_sim_time=duration,
            # a scripted wrench, or a node answering every state with one (``hardware:
            # wait_for_applied_wrench: true``, e.g. human_operator), is waited for in lockstep
            wait_for_applied_wrench=(bool(events) or bool(hw_params.get("wait_for_applied_wrench")))
            and ctx.mode == "lockstep",
            transport=ctx.transport,
        )
        hw = HardwareNode(
            parameter_overrides=_parameters(hw_params), cli_args=["--ros-args"], use_global_arguments=False
        )
        nodes.append(hw)
        for i, e in enumerate(events):  # the plant's own rule for which bodies take a wrench
            try:
                hw.plant.apply_wrench(e.body, e.force, e.torque)
            except CommandRejected as exc:
                raise ScenarioError(f"script.{i}: {exc}") from None
        hw.plant.clear_wrenches()
        for entry in spec.get("nodes", []) or []:
            cls = node_class(str(entry["type"]))
            nodes.append(
                cls(
                    parameter_overrides=_parameters(
                        {"transport": ctx.transport, **(entry.get("parameters") or {})}
                    ),
                    cli_args=ros_args_for({"name": entry.get("name"), "remap": entry.get("remap")}),
                    use_global_arguments=False,
                )
            )
        if events:
            nodes.append(ScriptedWrench(events, ctx.transport == "fast", use_global_arguments=False))
        input_nodes = extra_nodes() if extra_nodes is not None else []
        nodes.extend(input_nodes)
        probe = Probe(probe_topics or PROBE_TOPICS, ctx.transport == "fast", use_global_arguments=False)
        nodes.append(probe)
        recorder = None
        if ctx.record:
            from pandahrc.bags.recorder import DRAIN_PERIOD, LOCKSTEP_DRAIN_PERIOD, Recorder

            # log_time = simulated time (the hardware's /clock), as rosbag2 does under sim time;
            # in lockstep the chain's own thread writes the bag between its steps (no writer
            # thread to hand the GIL to) and drains less often, in realtime a writer thread keeps
            # the chunk compression off the paced thread
            lockstep = ctx.mode == "lockstep"
            recorder = Recorder(
                "scenario_recorder",
                ctx.record,
                topics=None,
                use_sim_time=True,
                writer_thread=not lockstep,
                drain_period=LOCKSTEP_DRAIN_PERIOD if lockstep else DRAIN_PERIOD,
            )
            nodes.append(recorder)
        for n in nodes:
            executor.add_node(n)
        if prepare is not None:
            prepare({n.get_name(): n for n in nodes})

        # wait (wall time) until the state has its subscribers and the commands their publisher
        expected_state_subs = 1 + len(spec.get("nodes", []) or []) + (1 if events else 0) + len(input_nodes)
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
            ready = hw.pub_joint_states.get_subscription_count() >= expected_state_subs
            ready = ready and (not hw.wait_for_wrench or hw.count_publishers(topics.APPLIED_WRENCH) >= 1)
            if ready and recorder is not None:
                ready = recorder.ready() if hasattr(recorder, "ready") else True
            if ready:
                break
        time.sleep(0.05)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.005)

        # what the set-up made (rclpy, MuJoCo, pinocchio, the nodes) is left out of every
        # collection during the run, as in a node process (process_settings): a full collection
        # walking it takes 50-120 ms here, a lockstep stall that ends in a resend (its garbage,
        # frozen too, is collected after unfreeze)
        gc.freeze()
        wall0 = time.perf_counter()
        hw.start()
        limit = wall0 + max(60.0, 30 * duration)
        if hw.paced:
            spin_paced(executor, [hw], until=lambda: hw.finished or time.perf_counter() > limit)
        bar = None
        if ctx.progress and not hw.paced:
            from tqdm import tqdm

            bar = tqdm(
                total=round(duration, 3),
                desc=f"{ctx.name} sim",
                unit="s",
                leave=False,
                mininterval=0.5,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total} s [{elapsed}<{remaining}]",
            )
        next_update = 0.0
        while not hw.finished and time.perf_counter() < limit:
            executor.spin_once(timeout_sec=0.05)
            if bar is not None and time.perf_counter() >= next_update:
                next_update = time.perf_counter() + 0.25
                bar.update(round(hw.plant.time_ns * 1e-9, 3) - bar.n)
        if bar is not None:
            bar.close()
        wall = time.perf_counter() - wall0
        for _ in range(50):  # drain in-flight messages into the probe/recorder
            executor.spin_once(timeout_sec=0.002)
        if not hw.finished:
            raise RuntimeError(
                f"scenario stalled at sim time {hw.plant.time_ns * 1e-9:.3f} s of {duration} s"
            )
        record_stats = recorder.close() if recorder is not None else None
        metrics: dict[str, Any] = {}
        if spec.get("metrics") is not None:
            metrics = metrics_function(spec["metrics"])(spec, probe, hw)
        extra: dict[str, Any] = {
            "wall_time_chain": wall,
            "chain_real_time_factor": hw.plant.time_ns * 1e-9 / wall if wall > 0 else None,
            "hardware_step_time_median": float(np.median(hw.step_times)) if hw.step_times else None,
            "rejected_commands": hw.rejected,
            "states_published": hw.states_published,
        }
        stats = hw.run_stats()  # every reflex of the run, with its cause, and how the robot ended
        for key in ROBOT_SUMMARY_KEYS:
            extra[key] = stats[key]
        if record_stats is not None:
            extra["recording"] = dataclasses.asdict(record_stats)
        if collect is not None:
            extra["collected"] = collect({n.get_name(): n for n in nodes}, probe, hw)
        return ScenarioOutcome(
            metrics=metrics,
            sim_duration=hw.plant.time_ns * 1e-9,
            digest=hw.digest(),
            control_command_success_rate=float(hw.plant.state.control_command_success_rate),
            extra=extra,
        )
    finally:
        gc.unfreeze()  # this run's objects are collectable again once the nodes are gone
        for n in nodes:
            with contextlib.suppress(Exception):  # already removed on failure paths
                executor.remove_node(n)
            n.destroy_node()
        executor.shutdown()
        if own_context:
            rclpy.try_shutdown()
