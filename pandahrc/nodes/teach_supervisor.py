"""``teach_supervisor``: runs the teaching session's script on ROS (the cycle is
:class:`~pandahrc.stages.teach_supervisor.TeachSupervisorStage`).

Not a controller: it plays the task program and the person's intentions, and logs what the
suite's nodes report, so the session can be summarised. Everything goes through the nodes'
public interfaces:

- subscribes ``/franka_robot_state_broadcaster/current_pose`` (one script step per pose),
  ``/joint_states`` (q at the start of the demonstration), the classifier's ``~/state`` (UInt8)
  and ``~/event`` (DiagnosticStatus), the safety filter's ``~/state`` (Float64MultiArray);
- publishes the task reference and the holds on the impedance controller's
  ``~/reference_trajectory`` (nav_msgs/Path) and the person's hand targets on the operator's
  ``~/engage`` (geometry_msgs/PointStamped, base frame);
- calls the operator's ``~/release`` (std_srvs/Trigger) and sets the impedance gains of the
  controller and of the safety filter (its nominal ``stiffness``/``damping`` must equal the
  controller's) through their parameter services.

The script's settings come in the read-only parameter ``script`` (YAML text, see
:class:`pandahrc.session.script.TeachScriptSettings`) with ``hole_axis``, ``tip_offset``, the
task gains and the teaching gains. Sim time = the stamps.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped, PoseStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from pandahrc.ros import topics
from pandahrc.ros.codecs import JointStateCodec, JointStateSample, PoseSample, PoseStampedCodec, UInt8Codec
from pandahrc.ros.conventions import BASE_FRAME, MessageRejected, ns_to_stamp, pose_vectors
from pandahrc.ros.parameters import ParameterSpec, declare_parameters, finite_array, finite_in, text
from pandahrc.ros.transport import STATE_QOS, TRANSPORT_PARAMETER, subscribe
from pandahrc.session.log import SessionLog
from pandahrc.session.script import TeachScript
from pandahrc.stages.teach_supervisor import Gains, PoseInput, Reference, TeachSupervisorStage

# the impedance controller's ranges (what the supervisor sets on it at every phase)
_STIFFNESS = finite_array(6, 0.0, 5000.0)
_DAMPING = finite_array(6, 0.0, 1000.0)
_NAME = text(256)

PARAMETERS = (
    ParameterSpec("script", "", "the session script (YAML text)", text(), read_only=True),
    ParameterSpec(
        "hole_axis", [0.42, 0.15], "x, y of the hole centre [m]", finite_array(2, -2.0, 2.0), read_only=True
    ),
    ParameterSpec("tip_offset", 0.05, "peg tip below the TCP [m]", finite_in(0.0, 0.5), read_only=True),
    ParameterSpec("task_stiffness", [150.0] * 3 + [15.0] * 3, "task K (6)", _STIFFNESS, read_only=True),
    ParameterSpec("task_damping", [50.0] * 3 + [10.0] * 3, "task D (6)", _DAMPING, read_only=True),
    ParameterSpec("teach_stiffness", [5.0] * 3 + [50.0] * 3, "teaching K (6)", _STIFFNESS, read_only=True),
    ParameterSpec("teach_damping", [10.0] * 3 + [3.0] * 3, "teaching D (6)", _DAMPING, read_only=True),
    ParameterSpec(
        "controller",
        "cartesian_impedance_controller",
        "impedance controller node name",
        _NAME,
        read_only=True,
    ),
    ParameterSpec(
        "safety_filter", "cbf_safety_filter", "safety filter node name ('' = none)", _NAME, read_only=True
    ),
    ParameterSpec("classifier", "contact_classifier", "contact classifier node name", _NAME, read_only=True),
    ParameterSpec("operator", "human_operator", "simulated person node name", _NAME, read_only=True),
    TRANSPORT_PARAMETER,
)


class TeachSupervisorNode(Node):
    """Subscribe, :meth:`TeachSupervisorStage.step`, send its commands; the log is the stage's."""

    def __init__(self, name: str = "teach_supervisor", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self._values = v = declare_parameters(self, PARAMETERS, None)
        self.stage = TeachSupervisorStage(v)
        self._contact = 0
        self._started, self._last_ns = False, 0
        ctrl, flt, clf, op = (str(v[k]) for k in ("controller", "safety_filter", "classifier", "operator"))
        self.pub_ref = self.create_publisher(Path, f"/{ctrl}/reference_trajectory", 10)
        self.pub_engage = self.create_publisher(PointStamped, f"/{op}/engage", 10)
        self.release_client = self.create_client(Trigger, f"/{op}/release")
        self.param_clients = {"controller": AsyncParameterClient(self, ctrl)}
        if flt:
            self.param_clients["safety_filter"] = AsyncParameterClient(self, flt)
            self.create_subscription(Float64MultiArray, f"/{flt}/state", self._on_safety, STATE_QOS)
        fast = v["transport"] == "fast"
        subscribe(self, PoseStampedCodec(BASE_FRAME), topics.CURRENT_POSE, self._on_pose, STATE_QOS, fast)
        subscribe(self, JointStateCodec(7, 7, 7), topics.JOINT_STATES, self._on_joints, STATE_QOS, fast)
        subscribe(self, UInt8Codec(), f"/{clf}/state", self._on_contact, STATE_QOS, fast)
        self.create_subscription(DiagnosticStatus, f"/{clf}/event", self._on_event, 50)

    @property
    def log(self) -> SessionLog:
        return self.stage.log

    @property
    def script(self) -> TeachScript:
        return self.stage.script

    # -- inputs ------------------------------------------------------------------------------
    def _on_contact(self, state: int) -> None:
        self._contact = state

    def _on_joints(self, msg: JointStateSample) -> None:
        if len(msg.position) == 7:
            self.stage.joint_state(msg.stamp_ns, msg.position)

    def _on_event(self, msg: DiagnosticStatus) -> None:
        self.stage.classifier_event({kv.key: kv.value for kv in msg.values}, msg.message)

    def _on_safety(self, msg: Float64MultiArray) -> None:
        labels = msg.layout.dim[0].label.split(",") if msg.layout.dim else []
        self.stage.safety_state(labels, msg.data)

    def _on_pose(self, msg: PoseSample) -> None:
        try:
            p, quat = pose_vectors(msg)
        except MessageRejected as exc:
            self.get_logger().warning(f"pose refused: {exc}", throttle_duration_sec=1.0)
            return
        if self._started and msg.stamp_ns <= self._last_ns:
            return  # a lockstep resend of a state already handled
        self._started, self._last_ns = True, msg.stamp_ns
        out = self.stage.step(PoseInput(msg.stamp_ns, p, quat, self._contact))
        if out.reference is not None:
            self._publish_path(out.reference)
        if out.gains is not None:
            self._set_gains(out.gains)
        if out.engage is not None:
            self._publish_engage(out.stamp_ns, out.engage)
        if out.release:
            self.release_client.call_async(Trigger.Request())

    # -- outputs --------------------------------------------------------------------------------
    def _publish_path(self, ref: Reference) -> None:
        path = Path()
        path.header.frame_id = BASE_FRAME
        x, y, z, w = (float(c) for c in ref.quaternion)
        for ns, ps in zip(ref.times_ns, ref.positions, strict=True):
            pose = PoseStamped()
            pose.header.frame_id = BASE_FRAME
            pose.header.stamp = ns_to_stamp(ns)
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (float(c) for c in ps)
            o = pose.pose.orientation
            o.x, o.y, o.z, o.w = x, y, z, w
            path.poses.append(pose)
        path.header.stamp = path.poses[0].header.stamp if path.poses else path.header.stamp
        self.pub_ref.publish(path)

    def _publish_engage(self, stamp_ns: int, point: np.ndarray) -> None:
        msg = PointStamped()
        msg.header.frame_id = BASE_FRAME
        msg.header.stamp = ns_to_stamp(stamp_ns)
        msg.point.x, msg.point.y, msg.point.z = (float(c) for c in point)
        self.pub_engage.publish(msg)

    def _set_gains(self, gains: Gains) -> None:
        params = [
            Parameter("stiffness", value=list(gains.stiffness)),
            Parameter("damping", value=list(gains.damping)),
        ]
        for target, client in self.param_clients.items():
            future = client.set_parameters(params)

            def done(f: Any, target: str = target) -> None:
                results = f.result().results if f.result() is not None else []
                ok = bool(results) and all(r.successful for r in results)
                self.stage.gains_result(gains.which, target, ok)
                if not ok:
                    reasons = "; ".join(r.reason for r in results)
                    self.get_logger().error(f"{gains.which} gains refused by {target}: {reasons}")

            future.add_done_callback(done)


def main(args: list[str] | None = None) -> None:
    from pandahrc.nodes.composition import run_single

    run_single(TeachSupervisorNode, args)
