"""One run of Paper III's robot: the hardware and ``cartesian_impedance_controller``, with a
task's scripted input (the demonstrating person or the snap-fit detent) and a time-indexed
reference.

``via="nodes"`` runs the real nodes composed over loopback DDS
(:func:`pandahrc.scenarios.chain.run_chain`; the input inside
:class:`~pandahrc.experiments.input_node.WrenchInputNode`), ``via="direct"`` the same stages on
the direct closed loop (:func:`pandahrc.experiments.closed_loop.run_closed_loop`); the same seed
gives the same joint-state stream bit for bit. The reference goes to the controller as a
``nav_msgs/Path`` (pose ``k`` stamped ``k`` ms: Paper III's ``xi_d[k]`` is the equilibrium of
cycle ``k``): through the node's ``~/reference_trajectory`` handler before the first state, or
to the stage directly. ``observe(state)`` is the experiment's ground truth: it sees every state
the plant steps to (the task's completion, from the simulator) and ends the run by returning
True.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pandahrc.experiments.learning.tasks import Task
from pandahrc.learning.pose_trajectory import PoseTrajectory
from pandahrc.plant.robot_state import RobotState
from pandahrc.ros import topics

NODE = "cartesian_impedance_controller"
VIA = ("nodes", "direct")
CYCLE_NS = 1_000_000


@dataclass
class ImpedanceRun:
    """What one run leaves: per state (from the initial one to the last) the joints and the EE
    pose, per answered state the controller's Cartesian force, and the digest."""

    digest: str
    via: str
    t: np.ndarray  # (n,) s
    q: np.ndarray  # (n, 7) rad
    dq: np.ndarray  # (n, 7) rad/s
    positions: np.ndarray  # (n, 3) EE position [m]
    quaternions: np.ndarray  # (n, 4) EE orientation [x, y, z, w]
    force: np.ndarray  # (m, 6) F of the law per answered state [N; Nm], m <= n
    final: RobotState


class _ForceTap:
    """Wraps the stage's ``step`` to keep the Cartesian force of every command."""

    def __init__(self) -> None:
        self.force: list[np.ndarray] = []

    def attach(self, stage: Any) -> None:
        step = stage.step

        def tapped(inputs: Any) -> Any:
            out = step(inputs)
            self.force.append(np.array(out.force, dtype=float))
            return out

        stage.step = tapped


def reference_path(reference: PoseTrajectory) -> Any:
    """``reference`` as the controller's ``nav_msgs/Path``: pose ``k`` stamped ``k`` ms."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path

    from pandahrc.ros.conventions import BASE_FRAME

    msg = Path()
    msg.header.frame_id = BASE_FRAME
    poses = []
    for k in range(len(reference)):
        p, q = reference.pose(k)
        ps = PoseStamped()
        ps.header.frame_id = BASE_FRAME
        stamp = k * CYCLE_NS
        ps.header.stamp.sec, ps.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        pos, ori = ps.pose.position, ps.pose.orientation
        pos.x, pos.y, pos.z = (float(v) for v in p)
        ori.x, ori.y, ori.z, ori.w = (float(v) for v in q)
        poses.append(ps)
    msg.poses = poses
    return msg


def _observe_plant(hardware: Any, observe: Callable[[RobotState], bool]) -> None:
    """Wraps the hardware node's ``plant.step``: ``observe`` sees every new state before it is
    published, and a True ends the run at it (the node's ``max_sim_time`` set to its stamp)."""
    plant = hardware.plant
    step = plant.step

    def observed(fresh: bool = True) -> RobotState:
        state = step(fresh=fresh)
        if observe(state):
            hardware.max_sim_ns = state.time_ns
        return state

    plant.step = observed


def run_impedance(
    task: Task,
    seed: int,
    controller: Mapping[str, Any],
    duration: float,
    via: str,
    reference: PoseTrajectory | None = None,
    person: Any = None,
    observe: Callable[[RobotState], bool] | None = None,
    transport: str = "fast",
) -> ImpedanceRun:
    """``duration`` s (at most) of the task's plant seeded ``seed`` under the controller's
    parameters ``controller``; ``person`` a stage answering every state with an applied wrench
    (the hardware waits for it); ``reference`` the controller's reference from ``t = 0``."""
    if via not in VIA:
        raise ValueError(f"via must be nodes or direct, got {via!r}")
    values = dict(controller)
    hardware = task.hardware_values(seed)
    path = reference_path(reference) if reference is not None else None
    keep = (topics.JOINT_STATES, topics.CURRENT_POSE)
    tap = _ForceTap()
    if via == "direct":
        from pandahrc.experiments.closed_loop import run_closed_loop
        from pandahrc.ros.codecs import pose_sample
        from pandahrc.ros.conventions import pose_vectors

        def prepare(stages: dict[str, Any]) -> None:
            stage = stages[NODE]
            tap.attach(stage)
            if path is not None:
                samples = [pose_sample(ps) for ps in path.poses]
                stage.set_reference([s.stamp_ns for s in samples], [pose_vectors(s) for s in samples])

        trace, hw = run_closed_loop(
            hardware,
            [(NODE, values)],
            duration,
            prepare=prepare,
            inputs=[person] if person is not None else None,
            series=keep,
            observe=observe,
        )
        series, digest, final = trace.series, trace.digest, hw.plant.state
    else:
        from geometry_msgs.msg import PoseStamped
        from sensor_msgs.msg import JointState

        from pandahrc.scenarios.chain import run_chain
        from pandahrc.scenarios.context import ScenarioContext

        chain_hardware = {k: v for k, v in hardware.items() if k not in ("seed", "scene", "clock_mode")}
        chain_hardware["wait_for_applied_wrench"] = person is not None
        spec = {
            "kind": "chain",
            "duration": duration,
            "scene": task.scene_spec(),
            "hardware": chain_hardware,
            # an empty list cannot be typed as a ROS parameter; empty lists here are the defaults
            "nodes": [{"type": NODE, "parameters": {k: v for k, v in values.items() if v != []}}],
        }
        ctx = ScenarioContext(NODE, spec, "lockstep", int(seed), None, False, None, transport)
        got: dict[str, Any] = {}

        def prepare_nodes(nodes: dict[str, Any]) -> None:
            node = nodes[NODE]
            tap.attach(node.stage)
            if path is not None:
                node._on_reference(path)  # the node's own ~/reference_trajectory handler
            if observe is not None:
                _observe_plant(nodes["hardware"], observe)

        def collect(nodes: dict[str, Any], probe: Any, hw: Any) -> None:
            got.update(series=probe.series, final=hw.plant.state)

        def inputs() -> list[Any]:
            from pandahrc.experiments.input_node import WrenchInputNode

            if person is None:
                return []
            return [WrenchInputNode("task_input", person, transport == "fast", use_global_arguments=False)]

        outcome = run_chain(
            ctx,
            collect=collect,
            prepare=prepare_nodes,
            extra_nodes=inputs,
            probe_topics={topics.JOINT_STATES: JointState, topics.CURRENT_POSE: PoseStamped},
        )
        series, digest, final = got["series"], outcome.digest or "", got["final"]
    t, joints = series[topics.JOINT_STATES].arrays()
    _, pose = series[topics.CURRENT_POSE].arrays()
    return ImpedanceRun(
        digest=digest,
        via=via,
        t=t,
        q=joints[:, :7],
        dq=joints[:, 7:14],
        positions=pose[:, :3],
        quaternions=pose[:, 3:],
        force=np.asarray(tap.force),
        final=final,
    )
