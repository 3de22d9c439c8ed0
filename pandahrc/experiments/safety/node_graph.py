"""One safety experiment's node graph, run through the real nodes or on the direct closed loop.

The graph: the hardware, the scenario's nodes in order (the nominal controller, then
``cbf_safety_filter`` with the controller's command remapped to its ``~/nominal_torque``), a
scripted person answering every state with a wrench (the hardware waits for it) and a moving
obstacle answering every state with the obstacle's pose at the next state's time (on
``/cbf_safety_filter/obstacle_poses/<name>``; then also with a zero wrench, so the hardware
steps only once the pose is out).

``via="nodes"``: :func:`pandahrc.scenarios.chain.run_chain` with the inputs as nodes;
``via="direct"``: :func:`pandahrc.experiments.closed_loop.run_closed_loop` with the same stages,
the pose handed to the filter stage as the node's subscription would. ``observe(state)`` sees
every state the plant steps to, both ways.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from rclpy.node import Node

from pandahrc.experiments.input_node import StateWithPose
from pandahrc.operator import minimum_jerk
from pandahrc.ros import topics
from pandahrc.ros.codecs import JointStateCodec, JointStateSample, PoseStampedCodec, WrenchStampedCodec
from pandahrc.ros.conventions import BASE_FRAME
from pandahrc.ros.transport import STATE_QOS, Outlet, subscribe
from pandahrc.scenarios.context import ScenarioContext
from pandahrc.stages.human_operator import AppliedWrench

FILTER = "cbf_safety_filter"
IMPEDANCE = "cartesian_impedance_controller"


@dataclass
class NodeGraph:
    nodes: list[tuple[str, Mapping[str, Any]]]  # (node type, parameters), in the graph's order
    q0: np.ndarray
    scene: Mapping[str, Any] | None
    sensing: str
    duration: float
    remap: dict[str, dict[str, str]] = field(default_factory=dict)  # node type -> {from: to}
    person: Any = None  # step(StateWithPose) -> AppliedWrench
    obstacle: Any = None  # step(StateWithPose) -> a pose (stamp_ns, name, position); at(stamp_ns)


@dataclass
class GraphRun:
    digest: str
    stages: dict[str, Any]  # node type -> its stage
    robot_mode: str


class ObstacleInput:
    """The moving obstacle as an input stage of the direct loop: no wrench of its own."""

    def __init__(self, obstacle: Any, body: str = "panda_hand") -> None:
        self.obstacle = obstacle
        self.body = body
        self.filter: Any = None

    def step(self, inputs: StateWithPose) -> AppliedWrench:
        pose = self.obstacle.step(inputs)
        if self.filter is not None:
            self.filter.move_obstacle(pose.name, pose.position, pose.stamp_ns)
        return AppliedWrench(inputs.stamp_ns, self.body, np.zeros(6), 0.0)


class ObstacleInputNode(Node):
    """Per joint state: the obstacle's pose to the filter, then a zero wrench (the hardware waits)."""

    def __init__(self, obstacle: Any, fast: bool = True, **kwargs: Any) -> None:
        super().__init__("experiment_obstacle", **kwargs)
        self.obstacle = obstacle
        self._last: int | None = None
        self.pub_pose = Outlet(
            self, PoseStampedCodec(BASE_FRAME), f"/{FILTER}/obstacle_poses/{obstacle.name}", 20, fast
        )
        self.pub = Outlet(self, WrenchStampedCodec("panda_hand"), topics.APPLIED_WRENCH, STATE_QOS, fast)
        subscribe(self, JointStateCodec(7, 7, 7), topics.JOINT_STATES, self._on_state, STATE_QOS, fast)

    def _on_state(self, msg: JointStateSample) -> None:
        if msg.stamp_ns != self._last:  # a lockstep resend gets only the wrench again
            self._last = msg.stamp_ns
            pose = self.obstacle.step(StateWithPose(msg.stamp_ns, msg.position, msg.velocity, np.zeros(3)))
            self.pub_pose.publish(pose.stamp_ns, pose.position, np.array([0.0, 0.0, 0.0, 1.0]))
        self.pub.publish(msg.stamp_ns, np.zeros(6))


def reference_path(
    position: np.ndarray, quaternion: np.ndarray, traj: Mapping[str, Any], duration: float
) -> tuple[list[int], list[tuple[np.ndarray, np.ndarray]]]:
    """The impedance controller's reference (its ``~/reference_trajectory``): per ms to
    ``duration``, minimum jerk from ``position`` by ``offset`` over ``duration`` s from ``start``,
    the orientation ``quaternion`` held."""
    p_end = position + np.asarray(traj.get("offset", [0.0, 0.0, 0.0]), dtype=float)
    t_move, T_move = float(traj.get("start", 0.5)), float(traj.get("duration", 4.0))
    steps = list(range(0, int(round(duration * 1000)) + 1))
    poses = [(minimum_jerk(position, p_end, T_move, k * 1e-3 - t_move)[0], quaternion) for k in steps]
    return [k * 1_000_000 for k in steps], poses


def run_graph(
    ctx: ScenarioContext,
    graph: NodeGraph,
    via: str,
    prepare: Callable[[dict[str, Any]], None],
    observe: Callable[[Any], None],
) -> GraphRun:
    """Run ``graph`` for its duration; ``prepare(stages by node type)`` before the first state."""
    if graph.person is not None and graph.obstacle is not None:
        raise ValueError("a safety graph has a scripted person or a moving obstacle, not both")
    if via == "direct":
        return _direct(ctx, graph, prepare, observe)
    if via == "nodes":
        return _nodes(ctx, graph, prepare, observe)
    raise ValueError(f"via must be nodes or direct, got {via!r}")


def _direct(
    ctx: ScenarioContext, graph: NodeGraph, prepare: Callable[..., None], observe: Callable[..., None]
) -> GraphRun:
    from pandahrc.experiments.closed_loop import run_closed_loop, scene_parameter

    hardware = {
        "q0": [float(v) for v in graph.q0],
        "seed": int(ctx.seed),
        "scene": scene_parameter(graph.scene),
        "clock_mode": "lockstep",
        "sensing": graph.sensing,
    }
    inputs: list[Any] = []
    obstacle_input = None
    if graph.person is not None:
        inputs.append(graph.person)
    if graph.obstacle is not None:
        obstacle_input = ObstacleInput(graph.obstacle)
        inputs.append(obstacle_input)

    def ready(stages: dict[str, Any]) -> None:
        if obstacle_input is not None:
            obstacle_input.filter = stages[FILTER]
        prepare(stages)

    trace, hw = run_closed_loop(
        hardware,
        graph.nodes,
        graph.duration,
        progress=bool(ctx.progress),
        prepare=ready,
        inputs=inputs,
        series=(),
        observe=observe,
    )
    return GraphRun(trace.digest, trace.stages, hw.plant.mode.name.lower())


def _nodes(
    ctx: ScenarioContext, graph: NodeGraph, prepare: Callable[..., None], observe: Callable[..., None]
) -> GraphRun:
    from pandahrc.scenarios.chain import run_chain

    entries = []
    for node_type, values in graph.nodes:
        entry: dict[str, Any] = {
            "type": node_type,
            # an empty list cannot be typed as a ROS parameter; empty lists here are the defaults
            "parameters": {k: v for k, v in values.items() if v != []},
        }
        if node_type in graph.remap:
            entry["remap"] = dict(graph.remap[node_type])
        entries.append(entry)
    spec = {
        "kind": "chain",
        "duration": graph.duration,
        "scene": dict(graph.scene or {}),
        "hardware": {
            "q0": [float(v) for v in graph.q0],
            "sensing": graph.sensing,
            "wait_for_applied_wrench": graph.person is not None or graph.obstacle is not None,
        },
        "nodes": entries,
    }
    run_ctx = ScenarioContext(
        ctx.name, spec, "lockstep", int(ctx.seed), None, bool(ctx.progress), None, ctx.transport
    )
    fast = ctx.transport == "fast"
    got: dict[str, Any] = {}

    def ready(nodes: dict[str, Any]) -> None:
        hw = nodes["hardware"]
        step = hw.plant.step

        def stepped(*args: Any, **kwargs: Any) -> Any:
            state = step(*args, **kwargs)
            observe(state)
            return state

        hw.plant.step = stepped
        got["stages"] = {node_type: nodes[node_type].stage for node_type, _ in graph.nodes}
        prepare(got["stages"])

    def inputs() -> list[Node]:
        from pandahrc.experiments.input_node import WrenchInputNode

        made: list[Node] = []
        if graph.person is not None:
            made.append(WrenchInputNode("experiment_person", graph.person, fast, use_global_arguments=False))
        if graph.obstacle is not None:
            made.append(ObstacleInputNode(graph.obstacle, fast, use_global_arguments=False))
        return made

    def collect(nodes: dict[str, Any], probe: Any, hw: Any) -> None:
        got["mode"] = hw.plant.mode.name.lower()

    outcome = run_chain(
        run_ctx,
        collect=collect,
        prepare=ready,
        extra_nodes=inputs,
        probe_topics={},
    )
    return GraphRun(outcome.digest or "", got["stages"], got["mode"])


@dataclass
class FilteredRun:
    run: GraphRun
    tap: Any  # the FilterTap of the filter stage: every cycle's filter outputs

    @property
    def filter(self) -> Any:
        """The filter's stage after the run."""
        return self.run.stages[FILTER]


def run_filtered(
    ctx: ScenarioContext,
    impedance: Mapping[str, Any],
    safety_filter: Mapping[str, Any],
    q0: np.ndarray,
    reference: tuple[list[int], list[tuple[np.ndarray, np.ndarray]]],
    observe: Callable[[Any], None],
    via: str | None = None,
    tap: Callable[[Any], None] | None = None,
    person: Any = None,
    obstacle: Any = None,
) -> FilteredRun:
    """The safety experiments' graph: the impedance controller on ``reference`` (stamps, poses),
    its command remapped to the filter's nominal, the filter, one scripted input; ``tap(filter
    stage)`` before the first state (a bench)."""
    from pandahrc.experiments.safety.metrics import FilterTap

    filter_tap = FilterTap()

    def prepare(stages: dict[str, Any]) -> None:
        stages[IMPEDANCE].set_reference(*reference)
        if tap is not None:
            tap(stages[FILTER])
        filter_tap.attach(stages[FILTER])

    graph = NodeGraph(
        nodes=[(IMPEDANCE, impedance), (FILTER, safety_filter)],
        remap={IMPEDANCE: {"/hardware/torque_command": f"/{FILTER}/nominal_torque"}},
        q0=q0,
        scene=ctx.get("scene"),
        sensing=str((ctx.get("plant") or {}).get("sensing", "ideal")),
        duration=reference[0][-1] * 1e-9,  # as long as the reference
        person=person,
        obstacle=obstacle,
    )
    return FilteredRun(run_graph(ctx, graph, via or ctx.via, prepare, observe), filter_tap)
