"""The direct closed loop: plant, the scenario's stages in the node graph's order, scripted
inputs and a trace, without ROS.

One lockstep cycle does what the composed chain does per state, with the same objects:

1. the state ``k`` (its stamp, ``q``, ``dq``) goes to every stage in the order of the node
   graph; a stage's command answers it (``plant.submit(interface, value, stamp_k)``);
2. the scripted wrench at ``t_k`` (:func:`~pandahrc.scenarios.chain.scripted_wrench`) is
   applied to its body;
3. the plant steps and the new state is traced.

The last state is answered too (as the nodes do; the hardware does not step again), so a
stage's own counters agree both ways.

The trace has the rows the chain's probe records (joint states, EE pose, estimated wrench in
libfranka's sign, ground-truth wrenches) and the hardware node's digest (sha256 of ``q``,
``dq``, ``tau_J`` of every state from the initial one), so a scenario's metrics and digest
come out the same ``--via direct`` and ``--via nodes`` (tested).
"""

from __future__ import annotations

import hashlib
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import yaml

from pandahrc.contact.state_machine import ContactState
from pandahrc.experiments.input_node import StateWithPose
from pandahrc.plant.robot_state import RobotMode, RobotState
from pandahrc.plant.simulated_panda import SimulatedPanda
from pandahrc.ros import topics
from pandahrc.ros.conventions import libfranka_sign
from pandahrc.scenarios.probe import Series
from pandahrc.stages.cartesian_impedance import CartesianImpedanceStage, JointStateInput
from pandahrc.stages.cbf_safety_filter import SafetyFilterInput, SafetyFilterStage
from pandahrc.stages.stiction_nullspace import StictionInput, StictionNullspaceStage

StageFactory = Callable[[Mapping[str, Any]], "StageLink"]


class StageLink(ABC):
    """One stage in the loop: what it reads of the state and what its output does to the plant."""

    def __init__(self, stage: Any, commands: bool) -> None:
        self.stage = stage
        self.commands = commands  # answers the state with a command (counts a fresh cycle)

    @abstractmethod
    def step(self, state: RobotState, plant: SimulatedPanda, bus: dict[str, Any]) -> None:
        """Answer ``state``; ``bus`` carries what one stage publishes for another (the contact
        state a scripted input sets for the next cycle)."""

    def connect(self, stages: Mapping[str, Any]) -> None:  # noqa: B027 (most links talk to none)
        """Meet the other stages (node type -> stage) whose topics, parameters or services this
        stage's node uses; called once, before the first state."""

    def finish(self, bus: dict[str, Any]) -> None:  # noqa: B027 (most links keep nothing back)
        """The last state was answered: take what this stage's node still receives of it."""


class StageTap(ABC):
    """Wraps a stage's ``step`` so an experiment keeps what every cycle computed, the same on
    the direct loop's stage and on a node's (``attach(node.stage)``)."""

    def __init__(self) -> None:
        self.stage: Any = None

    def attach(self, stage: Any) -> None:
        self.stage = stage
        step = stage.step

        def tapped(inputs: Any) -> Any:
            out = step(inputs)
            self.keep(inputs, out)
            return out

        stage.step = tapped

    @abstractmethod
    def keep(self, inputs: Any, out: Any) -> None:
        """Keep what this cycle's ``inputs`` and ``out`` hold (outside the stage's own step)."""


class ImpedanceLink(StageLink):
    def step(self, state: RobotState, plant: SimulatedPanda, bus: dict[str, Any]) -> None:
        out = self.stage.step(JointStateInput(state.time_ns, state.q, state.dq))
        plant.submit("torque", out.tau, state.time_ns)
        bus["impedance"] = out  # a safety filter after it reads this command as its nominal


class OperatorLink(StageLink):
    def __init__(self, stage: Any, commands: bool = False, with_pose: bool = False) -> None:
        super().__init__(stage, commands)
        self.with_pose = with_pose  # an experiment's input also reads the EE position

    def step(self, state: RobotState, plant: SimulatedPanda, bus: dict[str, Any]) -> None:
        if self.with_pose:
            inputs: Any = StateWithPose(
                state.time_ns, state.q, state.dq, state.ee_position, state.ee_quaternion
            )
        else:
            inputs = JointStateInput(state.time_ns, state.q, state.dq)
        out = self.stage.step(inputs)
        if out.classifier_state is not None:
            bus["classifier_state"] = int(out.classifier_state)
        plant.apply_wrench(out.body, out.wrench[:3], out.wrench[3:])  # force on the robot


class StictionLink(StageLink):
    """Reads what the node subscribes: the state, the external torque (libfranka's sign on the
    topic, flipped back) and the applied torque of ``desired_joint_states``."""

    def __init__(self, stage: Any, guidance: bool, auto: bool) -> None:
        super().__init__(stage, commands=True)
        self.guidance, self.auto = guidance, auto

    def step(self, state: RobotState, plant: SimulatedPanda, bus: dict[str, Any]) -> None:
        tau_ext = libfranka_sign(libfranka_sign(state.tau_ext_hat_filtered))
        label = bus.get("classifier_state")  # mode_source auto: a received label decides
        guidance = label == ContactState.COOP if self.auto and label is not None else self.guidance
        inputs = StictionInput(
            state.time_ns, state.q, state.dq, state.tau_J, tau_ext, state.tau_J_d, guidance
        )
        out = self.stage.step(inputs)
        plant.submit(out.interface, out.command, state.time_ns)


class MpviLink(StageLink):
    """Reads what the node subscribes: the state and the external wrench (libfranka's sign on
    the topic, flipped back to the force on the robot)."""

    def step(self, state: RobotState, plant: SimulatedPanda, bus: dict[str, Any]) -> None:
        from pandahrc.stages.mpvi_controller import MpviInput

        force = libfranka_sign(libfranka_sign(state.wrench_ext_hat))[:3]
        out = self.stage.step(MpviInput(state.time_ns, state.q, state.dq, force))
        plant.submit("torque", out.tau, state.time_ns)


def _mpvi(values: Mapping[str, Any]) -> StageLink:
    from pandahrc.stages.mpvi_controller import MpviStage

    return MpviLink(MpviStage(values), commands=True)


class SafetyFilterLink(StageLink):
    """Reads what the node subscribes: the impedance stage's command of this state (its
    ``~/nominal_torque``), the state, the external torque (libfranka's sign on the topic,
    flipped back) and the impedance status of the previous state (the node uses the newest
    status received, which in lockstep answers the previous state)."""

    def __init__(self, stage: Any) -> None:
        super().__init__(stage, commands=True)
        self._pose_error: np.ndarray | None = None

    def step(self, state: RobotState, plant: SimulatedPanda, bus: dict[str, Any]) -> None:
        nominal = bus.get("impedance")
        if nominal is None or nominal.stamp_ns != state.time_ns:
            raise ValueError("cbf_safety_filter: --via direct filters the cartesian_impedance_controller")
        tau_ext = libfranka_sign(libfranka_sign(state.tau_ext_hat_filtered))
        out = self.stage.step(
            SafetyFilterInput(state.time_ns, nominal.tau, state.q, state.dq, tau_ext, self._pose_error)
        )
        plant.submit("torque", out.tau, state.time_ns)
        bus["safety_filter"] = out  # its ~/state row
        if np.all(np.isfinite(nominal.error)):
            self._pose_error = -nominal.error  # dxi = xi_d - xi, as the node reads the status


def _safety_filter(values: Mapping[str, Any]) -> StageLink:
    return SafetyFilterLink(SafetyFilterStage(values))


def _impedance(values: Mapping[str, Any]) -> StageLink:
    return ImpedanceLink(CartesianImpedanceStage(values), commands=True)


def _operator(values: Mapping[str, Any]) -> StageLink:
    from pandahrc.stages.human_operator import HumanOperatorStage

    return OperatorLink(HumanOperatorStage(values))


def _stiction(values: Mapping[str, Any]) -> StageLink:
    if values["solver"] != "inline":
        raise ValueError(
            "stiction_nullspace_controller: --via direct needs solver: inline (a worker thread's "
            "solves land at wall-clock moments, so no run would repeat)"
        )
    guidance = values["manual_mode"] == "lead_through"
    auto = values["mode_source"] == "auto"
    return StictionLink(StictionNullspaceStage(values, solver="inline"), guidance, auto)


def _classifier(values: Mapping[str, Any]) -> StageLink:
    from pandahrc.experiments.contact.links import ContactClassifierLink

    return ContactClassifierLink(values)


def _supervisor(values: Mapping[str, Any]) -> StageLink:
    from pandahrc.experiments.teach.links import TeachSupervisorLink
    from pandahrc.stages.teach_supervisor import TeachSupervisorStage

    return TeachSupervisorLink(TeachSupervisorStage(values))


STAGES: dict[str, StageFactory] = {
    "cartesian_impedance_controller": _impedance,
    "contact_classifier": _classifier,
    "cbf_safety_filter": _safety_filter,
    "human_operator": _operator,
    "mpvi_controller": _mpvi,
    "stiction_nullspace_controller": _stiction,
    "teach_supervisor": _supervisor,
}
"""Node type -> ``factory(parameter values) -> link`` (the stage and how it meets the plant)."""


def node_defaults(node_type: str) -> dict[str, Any]:
    """The node's parameter defaults, from its own parameter table."""
    from pandahrc.nodes.registry import node_module

    return {spec.name: spec.default for spec in node_module(node_type).PARAMETERS}


def checked_values(node_type: str, given: Mapping[str, Any]) -> dict[str, Any]:
    """Defaults with ``given`` on top, each checked as the node checks it (``ValueError``)."""
    from pandahrc.nodes.registry import node_module

    specs = {spec.name: spec for spec in node_module(node_type).PARAMETERS}
    values = node_defaults(node_type)
    for name, value in given.items():
        spec = specs.get(name)
        if spec is None:
            raise ValueError(f"{node_type}: no parameter {name!r}")
        reason = spec.check(value) if spec.check is not None else None
        if reason:
            raise ValueError(f"{node_type}: {name} {reason}")
        values[name] = value
    return values


def set_stage_parameter(node_type: str, stage: Any, name: str, value: Any) -> str | None:
    """What the node's parameter service does with ``name := value``: the parameter's own check,
    then ``stage.configure``; the reason of a refusal (nothing changed), or None."""
    from pandahrc.nodes.registry import node_module

    spec = next((s for s in node_module(node_type).PARAMETERS if s.name == name), None)
    if spec is None:
        return f"{node_type}: no parameter {name!r}"
    reason = spec.check(value) if spec.check is not None else None
    if reason:
        return f"{name} {reason}"
    try:
        stage.configure({name: value})
    except ValueError as exc:
        return str(exc)
    return None


ROWS: dict[str, Callable[[RobotState], np.ndarray]] = {
    topics.JOINT_STATES: lambda s: np.concatenate([s.q, s.dq, s.tau_J]),
    topics.CURRENT_POSE: lambda s: np.concatenate([s.ee_position, s.ee_quaternion]),
    topics.EXTERNAL_WRENCH: lambda s: libfranka_sign(s.wrench_ext_hat),
    topics.GT_APPLIED_WRENCH: lambda s: s.gt_applied_wrench,
    topics.GT_CONTACT_WRENCH: lambda s: s.gt_contact_wrench,
    topics.EXTERNAL_JOINT_TORQUES: lambda s: libfranka_sign(s.tau_ext_hat_filtered),
    topics.DESIRED_JOINT_STATES: lambda s: np.concatenate([s.dq_d, s.tau_J_d]),
    topics.GT_FRICTION_TORQUES: lambda s: s.gt_friction,
}
"""Per topic, the row the chain's probe keeps of the message the hardware publishes for a state."""

PROBE_SERIES = (
    topics.JOINT_STATES,
    topics.CURRENT_POSE,
    topics.EXTERNAL_WRENCH,
    topics.GT_APPLIED_WRENCH,
    topics.GT_CONTACT_WRENCH,
)


@dataclass
class Trace:
    """What a direct run leaves: the probe's rows and the hardware's digest and counters."""

    series: dict[str, Series] = field(default_factory=dict)
    stages: dict[str, Any] = field(default_factory=dict)  # node type -> its stage
    digest: str = ""
    cycles: int = 0
    fresh_cycles: int = 0
    wall_time: float = 0.0

    def record(self, s: RobotState) -> None:
        t = s.time_ns
        for name, series in self.series.items():
            series.append(t, ROWS[name](s))


class DirectHardware:
    """The hardware node's role in the direct loop: its plant, digest and counters."""

    def __init__(self, plant: SimulatedPanda) -> None:
        self.plant = plant
        self.rejected = 0
        self.states_published = 0
        self.step_times: list[float] = []
        self._digest = hashlib.sha256()

    def trace(self, s: RobotState) -> None:
        self._digest.update(s.q.tobytes() + s.dq.tobytes() + s.tau_J.tobytes())
        self.states_published += 1

    def digest(self) -> str:
        return self._digest.hexdigest()


def run_closed_loop(
    hardware_values: Mapping[str, Any],
    nodes: list[tuple[str, Mapping[str, Any]]],
    duration: float,
    wrench: Callable[[float], np.ndarray] | None = None,
    wrench_body: str = "panda_hand",
    progress: bool = False,
    prepare: Callable[[dict[str, Any]], None] | None = None,
    inputs: list[Any] | None = None,
    series: tuple[str, ...] = PROBE_SERIES,
    observe: Callable[[RobotState], bool | None] | None = None,
) -> tuple[Trace, DirectHardware]:
    """Run ``duration`` s of lockstep cycles of the plant and the ``nodes``' stages;
    ``prepare(stages_by_node_type)`` is called once they exist (an experiment's tap); ``inputs``
    are an experiment's own stages answering every state with an applied wrench (a scripted
    person), after the nodes' stages, or links of its own that read more of the state;
    ``series`` the topics the trace keeps (:data:`ROWS`); ``observe(state)`` sees every state
    the plant steps to (an experiment's metrics, its ground-truth evaluation) and ends the run
    at that state by returning True."""
    from pandahrc.nodes.hardware_node import plant_config_from

    stages: list[StageLink] = []
    trace_stages: dict[str, Any] = {}
    for node_type, given in nodes:
        if node_type not in STAGES:
            raise ValueError(
                f"--via direct runs the stages of {', '.join(sorted(STAGES))}; this scenario also "
                f"has {node_type} (run it --via nodes)"
            )
        link = STAGES[node_type](checked_values(node_type, given))
        stages.append(link)
        trace_stages[node_type] = link.stage
    plant = SimulatedPanda(plant_config_from(checked_values("hardware_node", hardware_values)))
    hw = DirectHardware(plant)
    stages.extend(s if isinstance(s, StageLink) else OperatorLink(s, with_pose=True) for s in inputs or [])
    trace = Trace(series={name: Series() for name in series}, stages=trace_stages)
    for link in stages:
        link.connect(trace_stages)
    if prepare is not None:
        prepare(trace_stages)
    state = plant.state
    hw.trace(state)
    trace.record(state)
    max_ns = int(round(duration * 1e9))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=round(duration, 3), desc="direct", unit="s", leave=False, mininterval=0.5)
    wall0 = time.perf_counter()
    commanding = any(link.commands for link in stages)
    bus: dict[str, Any] = {}
    while state.time_ns < max_ns:
        for link in stages:
            link.step(state, plant, bus)
        if wrench is not None:
            w = wrench(state.time_ns * 1e-9)
            plant.apply_wrench(wrench_body, w[:3], w[3:])
        state = plant.step(fresh=commanding)
        trace.cycles += 1
        trace.fresh_cycles += commanding
        hw.trace(state)
        trace.record(state)
        if bar is not None and trace.cycles % 250 == 0:
            bar.update(round(state.time_ns * 1e-9, 3) - bar.n)
        if observe is not None and observe(state):
            break
    for link in stages:  # the nodes answer the last state too (the hardware then stops)
        link.step(state, plant, bus)
    for link in stages:
        link.finish(bus)
    if bar is not None:
        bar.close()
    trace.wall_time = time.perf_counter() - wall0
    for link in stages:
        if hasattr(link.stage, "close"):
            link.stage.close()
    trace.digest = hw.digest()
    return trace, hw


def scene_parameter(scene: Mapping[str, Any] | None) -> str:
    """The hardware's ``scene`` parameter text for a scenario's ``scene`` block."""
    return yaml.safe_dump({"scene": dict(scene or {})})


def run_chain_direct(ctx: Any) -> Any:
    """A ``kind: chain`` scenario on the direct closed loop: the same plant, stages, script and
    metrics as :func:`pandahrc.scenarios.chain.run_chain`, without ROS."""

    from pandahrc.scenarios.chain import WrenchEvent, script_body, scripted_wrench
    from pandahrc.scenarios.loader import ScenarioError

    spec = ctx.spec
    duration = float(spec.get("duration", 5.0))
    events = [WrenchEvent.from_mapping(e) for e in spec.get("script", []) or []]
    hardware = dict(spec.get("hardware") or {})
    waits = bool(hardware.pop("wait_for_applied_wrench", False))
    if not waits and any(e.get("type") == "human_operator" for e in spec.get("nodes", []) or []):
        raise ScenarioError(
            "--via direct: the node run does not wait for the operator's wrench (set "
            "hardware.wait_for_applied_wrench: true for a lockstep run both ways)"
        )
    hardware.update(seed=int(ctx.seed), scene=scene_parameter(spec.get("scene")), clock_mode="lockstep")
    nodes: list[tuple[str, Mapping[str, Any]]] = []
    for entry in spec.get("nodes", []) or []:
        if entry.get("remap"):
            raise ScenarioError(f"--via direct: node {entry.get('type')} has remaps; run it --via nodes")
        nodes.append((str(entry["type"]), dict(entry.get("parameters") or {})))
    try:
        trace, hw = run_closed_loop(
            hardware,
            nodes,
            duration,
            wrench=(lambda t: scripted_wrench(events, t)) if events else None,
            wrench_body=script_body(events),
            progress=bool(ctx.progress),
        )
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    metrics: dict[str, Any] = {}
    if spec.get("metrics"):
        from pandahrc.scenarios.registry import metrics_function

        metrics = metrics_function(spec["metrics"])(spec, trace, hw)
    return direct_outcome(trace, hw, metrics)


def direct_outcome(trace: Trace, hw: DirectHardware, metrics: dict[str, Any]) -> Any:
    """The :class:`~pandahrc.scenarios.context.ScenarioOutcome` of a direct run: its digest,
    the chain's figures and how the robot ended (the direct loop keeps no reflex log)."""
    from pandahrc.scenarios.context import ScenarioOutcome

    sim = hw.plant.time_ns * 1e-9
    return ScenarioOutcome(
        metrics=metrics,
        sim_duration=sim,
        digest=trace.digest,
        control_command_success_rate=float(hw.plant.state.control_command_success_rate),
        extra={
            "wall_time_chain": trace.wall_time,
            "chain_real_time_factor": sim / trace.wall_time if trace.wall_time > 0 else None,
            "rejected_commands": hw.rejected,
            "states_published": hw.states_published,
            "robot_mode": hw.plant.mode.name.lower(),
            "ended_in_reflex": hw.plant.mode == RobotMode.REFLEX,
            "reflex_errors": sorted(hw.plant.last_motion_errors),
        },
    )
