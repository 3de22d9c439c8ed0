"""``stiction_nullspace_controller``: Paper I's dual-mode controller as a node.

Core: :class:`pandahrc.stiction.dual_mode.DualModeController` (MPC point-to-point trajectory
with null-space motion against joint stiction, Eqs. 2-19; lead-through ``tau = tau_ext``,
Eq. 21; Algorithm 1). MPC re-solves run in a :class:`~pandahrc.stiction.solver_worker.SolverWorker`
thread, never in the state callback; a finished plan is handed over at its start time.

Subscribes
- ``/joint_states`` (sensor_msgs/JointState): answered with one command stamped like it;
- ``/franka_robot_state_broadcaster/external_joint_torques`` (JointState effort, libfranka sign;
  flipped with :func:`pandahrc.ros.conventions.libfranka_sign` to the torque ON the robot);
- ``/franka_robot_state_broadcaster/desired_joint_states`` (effort = tau_J_d, for the bumpless
  torque fade; without it ``tau_J - g(q)`` is used);
- ``~/goal`` (JointState, position = 7 goal joints [rad]) and ``~/goal_pose`` (PoseStamped, EE
  pose in ``panda_link0``; the joint goal is chosen by IK, the redundant solution closest to the
  current configuration or to mid-range, parameter ``ik_preference``);
- ``~/mode`` (std_msgs/String ``trajectory`` | ``lead_through``): manual mode switch;
- the contact classifier's state (parameter ``classifier_topic``, default
  ``/contact_classifier/state``; ``classifier_type`` ``uint8`` (std_msgs/UInt8, Paper II states
  FREE = 0, COLL = 1, COOP = 2) or ``string`` (std_msgs/String ``FREE``/``COLL``/``COOP``)).
  COOP means "a person is guiding": lead-through. With ``mode_source: auto`` the classifier
  decides while it is alive (a message within ``classifier_timeout`` s of wall time); otherwise,
  and with ``mode_source: manual``, the ``manual_mode`` parameter / ``~/mode`` topic decides.

Publishes
- ``/hardware/velocity_command`` (JointState velocity, dq_ref of Eq. 19) in trajectory mode,
- ``/hardware/torque_command`` (JointState effort, Eq. 21) in lead-through mode (the hardware
  node switches its interface by whichever command arrives, resetting its velocity integrator),
- ``~/status`` (diagnostic_msgs/DiagnosticStatus): mode, plans, late plans, failed solves,
  solve time median/max [s], fault.

Goal start: a goal (parameter ``goal``, or a topic) starts a motion at the next state, to be
reached ``duration`` s later.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.node import Node
from std_msgs.msg import String

from pandahrc.control.orientation import matrix_from_quat
from pandahrc.model.dynamics import RobotModel
from pandahrc.model.inverse_kinematics import solve_redundant
from pandahrc.nodes.step_times import StepTimes
from pandahrc.ros import topics
from pandahrc.ros.codecs import JointStateCodec, JointStateSample, PoseSample, PoseStampedCodec, UInt8Codec
from pandahrc.ros.conventions import BASE_FRAME, MessageRejected, joint_vector, libfranka_sign, pose_vectors
from pandahrc.ros.parameters import (
    ParameterSpec,
    declare_parameters,
    finite_in,
    integer_in,
    joint_positions,
    one_of,
    text,
)
from pandahrc.ros.transport import STATE_QOS, TRANSPORT_PARAMETER, Outlet, subscribe
from pandahrc.stages.stiction_nullspace import SOLVERS, StictionInput, StictionNullspaceStage
from pandahrc.stiction.dual_mode import Mode

COOP_STATE = 2  # pandahrc.contact.state_machine.ContactState.COOP

PARAMETERS = (
    ParameterSpec(
        "goal",
        [],
        "goal joints (7) [rad]; empty = none; setting it starts a motion",
        joint_positions(allow_empty=True),
    ),
    ParameterSpec("duration", 5.0, "time to reach a new goal, T_F - t_start [s]", finite_in(0.2, 600.0)),
    ParameterSpec(
        "alpha",
        0.3,
        "null-space amplitude alpha of Eq. 18 [rad/s] (0: off)",
        finite_in(0.0, 3.0),
        read_only=True,
    ),
    ParameterSpec(
        "nullspace_sampling_ms",
        1,
        "re-sample the unit null-space vector every k ms",
        integer_in(1, 1000),
        read_only=True,
        int_range=(1, 1000),
    ),
    ParameterSpec(
        "nullspace_period",
        0.0,
        "period T of Eq. 18 [s]; 0 = the trajectory length",
        finite_in(0.0, 600.0),
        read_only=True,
    ),
    ParameterSpec(
        "strategy",
        "CL",
        "initial state of each re-solve: CL (measured) or OL (previous plan)",
        one_of("CL", "OL"),
        read_only=True,
    ),
    ParameterSpec("horizon", 25, "MPC horizon H", integer_in(2, 200), read_only=True, int_range=(2, 200)),
    ParameterSpec("metaperiod", 0.1, "re-solve period [s]", finite_in(0.01, 10.0), read_only=True),
    ParameterSpec(
        "computation_delay",
        0.02,
        "planned solve time t_k - t_s [s] (< metaperiod)",
        finite_in(0.001, 5.0),
        read_only=True,
    ),
    ParameterSpec(
        "velocity_interpolation",
        "linear",
        "linear (node velocities) or foh (exact Eq. 5)",
        one_of("linear", "foh"),
        read_only=True,
    ),
    ParameterSpec(
        "blend_time",
        0.05,
        "torque fade into tau_ext on entering lead-through [s]",
        finite_in(0.0, 2.0),
        read_only=True,
    ),
    ParameterSpec(
        "velocity_limit_scale",
        0.98,
        "|dq_ref| <= scale dq_max of the Panda (room for the velocity loop's overshoot)",
        finite_in(0.1, 1.0),
        read_only=True,
    ),
    ParameterSpec(
        "nullspace_bound_floor",
        0.0,
        "keep at least this fraction of each MPC bound when the null-space motion shrinks it "
        "(0: refuse the plan instead)",
        finite_in(0.0, 1.0),
        read_only=True,
    ),
    ParameterSpec(
        "mode_source",
        "auto",
        "auto (contact classifier while alive, else manual) or manual",
        one_of("auto", "manual"),
    ),
    ParameterSpec(
        "manual_mode",
        "trajectory",
        "trajectory or lead_through (manual switch)",
        one_of("trajectory", "lead_through"),
    ),
    ParameterSpec(
        "classifier_topic",
        "/contact_classifier/state",
        "contact classifier state topic",
        text(256),
        read_only=True,
    ),
    ParameterSpec(
        "classifier_type",
        "uint8",
        "uint8 (COOP = 2) or string ('COOP')",
        one_of("uint8", "string"),
        read_only=True,
    ),
    ParameterSpec(
        "classifier_timeout",
        0.5,
        "classifier considered gone after this wall time [s]",
        finite_in(0.01, 60.0),
    ),
    ParameterSpec(
        "ik_preference",
        "current",
        "IK among redundant solutions: closest to current or mid",
        one_of("current", "mid"),
    ),
    ParameterSpec(
        "solver",
        "worker",
        "MPC re-solves: worker (a background thread; the 1 kHz stream never waits) or inline "
        "(solved in the cycle: a lockstep run is the same however long a solve takes)",
        one_of(*SOLVERS),
        read_only=True,
    ),
    TRANSPORT_PARAMETER,
)


class StictionNullspaceControllerNode(Node):
    def __init__(self, name: str = "stiction_nullspace_controller", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self._values = declare_parameters(self, PARAMETERS, self._apply)
        v = self._values
        self.stage = StictionNullspaceStage(v, solver=str(v["solver"]))
        self._ik_model = RobotModel()  # the IK thread's own (pinocchio data is not thread-safe)
        self._ik_lock = threading.Lock()
        self._manual_guidance = v["manual_mode"] == "lead_through"
        self._classifier_coop = False
        self._classifier_wall = -np.inf
        self._tau_ext = np.zeros(7)
        self._tau_desired: np.ndarray | None = None
        self.step_times = StepTimes()
        self.commands_sent = {"velocity": 0, "torque": 0}
        self._last: Any = None  # the last command (answers a resent state again)

        fast = v["transport"] == "fast"
        self.pub_velocity = Outlet(self, JointStateCodec(0, 7, 0), topics.VELOCITY_COMMAND, STATE_QOS, fast)
        self.pub_torque = Outlet(self, JointStateCodec(0, 0, 7), topics.TORQUE_COMMAND, STATE_QOS, fast)
        self.pub_status = self.create_publisher(DiagnosticStatus, "~/status", 10)
        subscribe(
            self,
            JointStateCodec(7, 7, 7),
            topics.JOINT_STATES,
            self._on_state,
            STATE_QOS,
            fast,
            self._refuse_state,
        )
        subscribe(
            self, JointStateCodec(0, 0, 7), topics.EXTERNAL_JOINT_TORQUES, self._on_tau_ext, STATE_QOS, fast
        )
        subscribe(
            self,
            JointStateCodec(0, 7, 7),
            topics.DESIRED_JOINT_STATES,
            self._on_desired,
            STATE_QOS,
            fast,
            self._drop_desired,
        )
        subscribe(self, JointStateCodec(7, 0, 0), "~/goal", self._on_goal, 5, fast)
        subscribe(self, PoseStampedCodec(BASE_FRAME), "~/goal_pose", self._on_goal_pose, 5, fast)
        self.create_subscription(String, "~/mode", self._on_mode, 5)
        if v["classifier_type"] == "uint8":
            subscribe(self, UInt8Codec(), str(v["classifier_topic"]), self._on_classifier_uint8, 20, fast)
        else:
            self.create_subscription(String, str(v["classifier_topic"]), self._on_classifier_string, 20)
        self.create_timer(0.5, self._publish_status)

    # -- parameters / inputs -------------------------------------------------------------
    def _apply(self, changed: dict[str, Any]) -> None:
        if hasattr(self, "stage"):
            self.stage.configure(changed)  # ValueError: a goal outside the joint bounds
        self._values = {**self._values, **changed}
        if "manual_mode" in changed:
            self._manual_guidance = changed["manual_mode"] == "lead_through"

    @property
    def controller(self) -> Any:
        """The dual-mode controller (mode, plans, statistics)."""
        return self.stage.controller

    def _refuse_state(self, reason: str) -> None:
        self.get_logger().warning(f"joint state refused: {reason}", throttle_duration_sec=1.0)

    def _drop_desired(self, reason: str) -> None:
        self._tau_desired = None

    def _on_goal(self, msg: JointStateSample) -> None:
        try:
            self.stage.set_goal(joint_vector(msg, "position"))
        except (MessageRejected, ValueError) as exc:
            self.get_logger().warning(f"goal refused: {exc}")

    def _on_goal_pose(self, msg: PoseSample) -> None:
        """IK (~0.1 s) runs in its own thread with its own model, off the 1 kHz path."""
        try:
            position, quat = pose_vectors(msg)
        except MessageRejected as exc:
            self.get_logger().warning(f"goal pose refused: {exc}")
            return
        if self.stage.q_last is None:
            self.get_logger().warning("goal pose refused: no joint state received yet")
            return
        q_now = self.stage.q_last.copy()
        prefer = str(self._values["ik_preference"])

        def solve() -> None:
            with self._ik_lock:
                ik = solve_redundant(self._ik_model, position, matrix_from_quat(quat), q_now, prefer=prefer)
            if not ik.converged:
                self.get_logger().warning(
                    f"goal pose refused: IK did not converge (error {ik.position_error:.4f} m, "
                    f"{ik.orientation_error:.4f} rad)"
                )
                return
            try:
                self.stage.set_goal(ik.q)
            except ValueError as exc:
                self.get_logger().warning(f"goal pose refused: {exc}")

        threading.Thread(target=solve, name="goal-ik", daemon=True).start()

    def _on_mode(self, msg: String) -> None:
        mode = msg.data.strip().lower()
        if mode not in ("trajectory", "lead_through"):
            self.get_logger().warning(f"mode {msg.data!r} refused (trajectory | lead_through)")
            return
        self._manual_guidance = mode == "lead_through"

    def _on_classifier_uint8(self, state: int) -> None:
        self._classifier_coop = state == COOP_STATE
        self._classifier_wall = time.monotonic()

    def _on_classifier_string(self, msg: String) -> None:
        self._classifier_coop = msg.data.strip().upper() == "COOP"
        self._classifier_wall = time.monotonic()

    def _on_tau_ext(self, msg: JointStateSample) -> None:
        try:
            self._tau_ext = libfranka_sign(joint_vector(msg, "effort"))
        except MessageRejected as exc:
            self.get_logger().warning(f"external torque refused: {exc}", throttle_duration_sec=1.0)

    def _on_desired(self, msg: JointStateSample) -> None:
        try:
            self._tau_desired = joint_vector(msg, "effort")
        except MessageRejected:
            self._tau_desired = None

    def guidance(self) -> bool:
        """Algorithm 1 line 1: is a person guiding the robot?"""
        v = self._values
        alive = time.monotonic() - self._classifier_wall <= float(v["classifier_timeout"])
        if v["mode_source"] == "auto" and alive:
            return self._classifier_coop
        return self._manual_guidance

    # -- the cycle -------------------------------------------------------------------------
    def _on_state(self, msg: JointStateSample) -> None:
        t0 = time.perf_counter()
        try:
            q = joint_vector(msg, "position")
            dq = joint_vector(msg, "velocity")
            tau_J = joint_vector(msg, "effort")
        except MessageRejected as exc:
            self.get_logger().warning(f"joint state refused: {exc}", throttle_duration_sec=1.0)
            return
        if self._last is not None and msg.stamp_ns == self._last.stamp_ns:
            out = self._last  # a lockstep resend: the same answer, the controller does not advance
        else:
            out = self._last = self.stage.step(
                StictionInput(msg.stamp_ns, q, dq, tau_J, self._tau_ext, self._tau_desired, self.guidance())
            )
        while self.stage.refused:
            self.get_logger().warning(f"goal refused: {self.stage.refused.pop(0)}")
        if out.interface == "torque":
            self.pub_torque.publish(out.stamp_ns, effort=out.command)
        else:
            self.pub_velocity.publish(out.stamp_ns, velocity=out.command)
        self.commands_sent[out.interface] += 1
        self.step_times.append(time.perf_counter() - t0)

    def _publish_status(self) -> None:
        c = self.controller
        st = c.stats
        times = np.asarray(st.solve_times[-200:], dtype=float)
        msg = DiagnosticStatus()
        msg.name = self.get_name()
        msg.level = DiagnosticStatus.WARN if st.fault else DiagnosticStatus.OK
        msg.message = Mode(c.mode).name.lower()
        values = {
            "mode": Mode(c.mode).name.lower(),
            "plans_installed": str(st.plans_installed),
            "late_plans": str(st.late_plans),
            "failed_solves": str(st.failed_solves),
            "solve_time_median": f"{float(np.median(times)) if times.size else 0.0:.6f}",
            "solve_time_max": f"{float(np.max(times)) if times.size else 0.0:.6f}",
            "t_final": f"{c.t_final:.3f}",
            "fault": st.fault,
        }
        msg.values = [KeyValue(key=k, value=val) for k, val in values.items()]
        self.pub_status.publish(msg)

    def destroy_node(self) -> None:
        self.stage.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    from pandahrc.nodes.composition import run_single

    # the MPC worker and the 1 kHz callback share the GIL: hand it over every 0.5 ms
    sys.setswitchinterval(5e-4)
    run_single(StictionNullspaceControllerNode, args)
