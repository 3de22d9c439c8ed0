"""``cbf_safety_filter``: the SCBF safety filters of Papers IV and V between a controller and the robot.

Wiring (topic remapping): the nominal controller's ``/hardware/torque_command`` is remapped to
``~/nominal_torque``; this node answers every nominal command (sensor_msgs/JointState effort,
torque without gravity) with the filtered command on ``/hardware/torque_command``, stamped like
the nominal (lockstep-ready). The joint state with the same stamp (``/joint_states``) is used;
a nominal that arrives before its state waits for it.

Pass-through: with ``enabled: false``, or when the nominal satisfies every barrier row (no
obstacle near), the received message is republished as it is (bit-identical effort).

Modes (``mode``): ``cartesian`` (Paper IV, :class:`pandahrc.safety.cartesian_filter.CartesianSafetyFilter`,
``dof`` 6 = joint 7 locked or 7), ``nullspace`` (Paper V,
:class:`pandahrc.safety.nullspace_filter.NullspaceSafetyFilter`), ``both`` (Cartesian first, then the
null-space filter on its output).

QP solver (``solver``): proxsuite (the default) or daqp behind the same interface
(:func:`pandahrc.safety.qp_solver.dense_qp`); a change rebuilds both filters, as every parameter
change does.

Nominal impedance terms: the QPs need only the nominal torque and the robot state. The
interpretation of the Cartesian correction as ``K'``, ``D'`` (Eqs. 48-51) and the tank need the
nominal ``K``, ``D`` (parameters ``stiffness``/``damping``, which must equal the controller's) and the
pose error ``dxi = xi_d - xi``, read from the impedance controller's status
(``impedance_status_topic``, ``[e (6), F (6)]`` with ``e = x - x_d``). That message carries no
stamp, so the newest one is used (in lockstep it answers the previous state: one cycle old).
The null-space mode assumes the nominal's null-space term is Paper V Eq. 15 with the parameters
``nullspace_stiffness``/``nullspace_damping`` and ``q_D`` = ``q_desired`` (when empty: Eq. 16 for the
current EE pose, tracked by 2 iterations per cycle).

Protected geometry of the Cartesian filter (``protected_geometry``): ``tcp`` is Paper IV's single
point (``D_s = safety_distance + r_o``); ``hand`` gives one row per obstacle for each of the hand
and both finger capsules (:mod:`pandahrc.safety.protected`, beyond the paper: an object beside the
palm or a finger is not seen by the TCP row), ``D_s,i = r_i + r_o + protection_clearance``, and
``~/state`` then carries ``h`` obstacle-major, three per obstacle.

External torque: ``/franka_robot_state_broadcaster/external_joint_torques`` (libfranka sign,
flipped here to the force on the robot; zero until received).

Input delivery (``poll_state``, read-only): with ``true`` (the default) the joint states and the
external torques are held by DDS and taken when a nominal arrives, so one cycle wakes the process
twice (the nominal and the controller's status) instead of four times; a nominal whose joint
state is not there yet is retried every :data:`RETRY_PERIOD` until it is, and waiting nominals
are answered in stamp order. ``false``: one executor callback per message. The filter sees the
same inputs either way (tested: the same commands, bit for bit).

Obstacles: parameters ``sphere_obstacles`` ``[x, y, z, r] * n`` and ``capsule_obstacles``
``[ax, ay, az, bx, by, bz, r] * n`` with ``obstacle_names`` (spheres first); at run time
``~/obstacles`` (visualization_msgs/MarkerArray: ``ns`` = name; SPHERE with ``scale.x`` the diameter,
or LINE_STRIP with two points and ``scale.x`` the diameter = capsule; ADD/MODIFY adds or moves,
DELETE removes, DELETEALL clears) and ``~/obstacle_poses/<name>`` (geometry_msgs/PoseStamped: new
centre of a named obstacle). The newest pose is used; velocities are estimated from the stamps.

Published: ``~/state`` (std_msgs/Float64MultiArray, labelled layout, every step while someone
subscribes, looked up every 200 steps: see :data:`STATE_LABELS`, then ``h`` of every barrier),
``~/status`` (diagnostic_msgs/DiagnosticStatus, 10 Hz and on each fallback: mode, QP status,
newest h_min, fallback count and reasons, obstacles) and ``~/markers``
(visualization_msgs/MarkerArray, ``marker_rate`` Hz of simulated time while someone listens: every
obstacle as its safety shell, radius + ``safety_distance``, coloured by whether the filter is idle,
correcting or fell back; :func:`pandahrc.ros.markers.safety_markers`).
"""

from __future__ import annotations

import functools
import time
from collections import deque
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.node import Node
from visualization_msgs.msg import Marker, MarkerArray

from pandahrc.geometry import Capsule, Sphere
from pandahrc.nodes.step_times import StepTimes
from pandahrc.ros import topics
from pandahrc.ros.codecs import (
    Float64MultiArrayCodec,
    JointStateCodec,
    JointStateSample,
    PoseSample,
    PoseStampedCodec,
)
from pandahrc.ros.conventions import (
    BASE_FRAME,
    MessageRejected,
    joint_state_or_refuse,
    joint_vector,
    libfranka_sign,
    pose_vectors,
    stamp_to_ns,
)
from pandahrc.ros.markers import safety_markers
from pandahrc.ros.parameters import (
    ParameterSpec,
    declare_parameters,
    finite_array,
    finite_in,
    integer_in,
    joint_positions,
    names,
    one_of,
    text,
)
from pandahrc.ros.transport import (
    STATE_QOS,
    TRANSPORT_PARAMETER,
    ArrayOutlet,
    Outlet,
    PolledInputs,
    subscribe,
)
from pandahrc.safety.protected import CHOICES
from pandahrc.safety.qp_solver import TWO_VARIABLE_QP_SOLVERS
from pandahrc.stages.cbf_safety_filter import (
    QP_STATUS_CODES,
    STATE_LABELS,
    SafetyFilterInput,
    SafetyFilterOutput,
    SafetyFilterStage,
)

PARAMETERS = (
    ParameterSpec("enabled", True, "false: republish the nominal command unchanged"),
    ParameterSpec(
        "mode",
        "cartesian",
        "cartesian (Paper IV) | nullspace (Paper V) | both",
        one_of("cartesian", "nullspace", "both"),
    ),
    ParameterSpec("dof", 6, "Cartesian filter: 6 (joint 7 locked, Paper IV) or 7", integer_in(6, 7)),
    ParameterSpec("gamma", 1.0, "kappa(h) = gamma h^Z, gamma > 0", finite_in(-1e6, 1e6)),
    ParameterSpec("exponent", 3, "Z of kappa, a positive odd integer", integer_in(-1000, 1000)),
    ParameterSpec(
        "safety_distance",
        0.05,
        "D_s [m] (surface clearance; + obstacle/capsule radius)",
        finite_in(-10.0, 10.0),
    ),
    ParameterSpec("braking_acceleration", 10.0, "a_br [m/s^2] > 0", finite_in(-1e4, 1e4)),
    ParameterSpec(
        "protected_geometry",
        "tcp",
        "Cartesian filter: tcp (the paper's TCP point, D_s = safety_distance + r_o) | hand (hand and "
        "finger capsules, one row each, D_s,i = r_i + r_o + protection_clearance)",
        one_of(*CHOICES),
    ),
    ParameterSpec(
        "protection_clearance",
        0.0,
        "protected_geometry hand: surface distance kept to every obstacle [m] in [0, 1]",
        finite_in(0.0, 1.0),
    ),
    ParameterSpec(
        "protected_tool",
        [],
        "protected_geometry hand: a held tool as one more capsule, [ax, ay, az, bx, by, bz, radius] "
        "in the panda_hand frame [m]; empty = none",
        finite_array((0, 7), -1.0, 1.0),
    ),
    ParameterSpec(
        "stiffness",
        [250.0, 250.0, 250.0, 10.0, 10.0, 10.0],
        "nominal K of the impedance controller (6) [N/m x3, Nm/rad x3]",
        finite_array(6, 0.0, 5000.0),
    ),
    ParameterSpec("damping", [], "nominal D (6); empty = 2 sqrt(K)", finite_array((0, 6), 0.0, 1000.0)),
    ParameterSpec("nullspace_stiffness", 10.0, "nominal k_n of Eq. 15 [Nm/rad]", finite_in(-1e4, 1e4)),
    ParameterSpec(
        "nullspace_damping", -1.0, "nominal d_n [Nm s/rad]; < 0 = 2 sqrt(k_n)", finite_in(-1e4, 1e4)
    ),
    ParameterSpec(
        "nullspace_ramp",
        [],
        "the nominal's k_n ramps in (raised cosine) from t0 over T: [t0, T] [s of sim time]; empty = none",
        finite_array((0, 2), 0.0, 1e4),
    ),
    ParameterSpec("beta", 1.0, "W_z = diag(1, beta) (Paper V Eq. 28)", finite_in(-1e6, 1e6)),
    ParameterSpec(
        "activation_distance",
        0.3,
        "null space: links farther than this add no row [m]",
        finite_in(-10.0, 10.0),
    ),
    ParameterSpec(
        "q_desired",
        [],
        "q_D (7) [rad]; empty = Eq. 16 for the current EE pose",
        joint_positions(allow_empty=True),
    ),
    ParameterSpec("tank_initial_energy", 2.0, "T(0) [J]", finite_in(-1e6, 1e6)),
    ParameterSpec("tank_floor", 0.1, "delta [J] > 0", finite_in(-1e6, 1e6)),
    ParameterSpec("tank_ceiling", 4.0, "T_bar [J]", finite_in(-1e6, 1e6)),
    ParameterSpec(
        "fallback_joint_damping",
        [40.0, 40.0, 40.0, 40.0, 10.0, 10.0, 5.0],
        "Cartesian fallback tau = C dq - D_j dq [Nm s/rad] (7)",
        finite_array(7, 0.0, 200.0),
    ),
    ParameterSpec(
        "fallback_nullspace_damping", 20.0, "null-space fallback d_n' [Nm s/rad]", finite_in(-1e4, 1e4)
    ),
    ParameterSpec(
        "sphere_obstacles",
        [],
        "[x, y, z, r] per sphere [m]",
        finite_array(range(0, 4 * 64 + 1, 4), -10.0, 10.0),
    ),
    ParameterSpec(
        "capsule_obstacles",
        [],
        "[ax, ay, az, bx, by, bz, r] per capsule [m]",
        finite_array(range(0, 7 * 64 + 1, 7), -10.0, 10.0),
    ),
    ParameterSpec(
        "obstacle_names", [""], "names of the parameter obstacles (spheres first); [''] = auto", names(128)
    ),
    ParameterSpec(
        "solver",
        "proxsuite",
        "QP solver of both filters: proxsuite (the default) | daqp (dual active set) | closed_form "
        "(mode nullspace only: Eq. 45's two-variable QP solved exactly); a change rebuilds the filters, "
        "as every parameter change does",
        one_of(*TWO_VARIABLE_QP_SOLVERS),
    ),
    ParameterSpec(
        "marker_rate",
        10.0,
        "~/markers rate (obstacle shells of radius r + safety_distance) [Hz of simulated time] (0: off)",
        finite_in(0.0, 1000.0),
        read_only=True,
    ),
    ParameterSpec(
        "impedance_status_topic",
        topics.IMPEDANCE_STATUS,
        "status [e (6), F (6)] of the nominal impedance controller (pose error for Eqs. 48-51)",
        text(256),
        read_only=True,
    ),
    ParameterSpec(
        "poll_state",
        True,
        "true: joint states and external torques taken when a nominal arrives (one wake per cycle); "
        "false: a callback per message",
        read_only=True,
    ),
    TRANSPORT_PARAMETER,
)

RETRY_PERIOD = 2e-4
"""[s] between two looks for the joint state of a nominal that arrived before it (``poll_state``)."""


class CbfSafetyFilterNode(Node):
    """Subscribe, :meth:`SafetyFilterStage.step`, publish; parameters go to the stage."""

    def __init__(self, name: str = "cbf_safety_filter", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self._values = declare_parameters(self, PARAMETERS, self._apply)
        self.stage = SafetyFilterStage(self._values)  # raises ValueError on invalid start-up parameters
        self._tau_ext = np.zeros(7)
        self._pose_error: np.ndarray | None = None
        self._states: deque[tuple[int, np.ndarray, np.ndarray]] = deque(maxlen=8)
        self._pending: deque[JointStateSample] = deque(maxlen=8)
        self.step_times = StepTimes()
        self._last_qp_status = "inactive"
        self._last_h_min = float("inf")
        self._last_stamp: int | None = None  # the last nominal stepped, and its answer
        self._last_tau = np.zeros(7)
        self._cycle = 0
        self._state_listened = False

        fast = self._fast = self._values["transport"] == "fast"
        self.pub_cmd = Outlet(self, JointStateCodec(0, 0, 7), topics.TORQUE_COMMAND, STATE_QOS, fast)
        self.pub_state = ArrayOutlet(self, "~/state", ",".join(STATE_LABELS) + ",h...", STATE_QOS, fast)
        self.pub_status = self.create_publisher(DiagnosticStatus, "~/status", 10)
        subscribe(self, JointStateCodec(0, 0, 7), "~/nominal_torque", self._on_nominal, STATE_QOS, fast)
        self._polled: PolledInputs | None = None
        if self._values["poll_state"]:
            self._polled = PolledInputs(self)
            self._polled.add(JointStateCodec(7, 7, 7), topics.JOINT_STATES, self._hold_state, fast)
            self._polled.add(JointStateCodec(0, 0, 7), topics.EXTERNAL_JOINT_TORQUES, self._on_tau_ext, fast)
            self._retry = self.create_timer(RETRY_PERIOD, self._retry_pending)
            self._retry.cancel()
        else:
            subscribe(self, JointStateCodec(7, 7, 7), topics.JOINT_STATES, self._on_state, STATE_QOS, fast)
            subscribe(
                self,
                JointStateCodec(0, 0, 7),
                topics.EXTERNAL_JOINT_TORQUES,
                self._on_tau_ext,
                STATE_QOS,
                fast,
            )
        subscribe(
            self,
            Float64MultiArrayCodec(12, topics.IMPEDANCE_STATUS_LAYOUT),
            str(self._values["impedance_status_topic"]),
            self._on_impedance_status,
            STATE_QOS,
            fast,
        )
        self.create_subscription(MarkerArray, "~/obstacles", self._on_markers, 20)
        self.pub_markers = self.create_publisher(MarkerArray, "~/markers", 10)
        rate = float(self._values["marker_rate"])
        self._marker_period_ns = int(round(1e9 / rate)) if rate > 0 else 0
        self._next_marker_ns = 0
        self._pose_subs: dict[str, Any] = {}
        self._refresh_pose_subscriptions()
        self.create_timer(0.1, self._publish_status)

    # -- the stage's parts (read by tests and tools) ---------------------------------------
    @property
    def cartesian(self) -> Any:
        return self.stage.cartesian

    @property
    def nullspace(self) -> Any:
        return self.stage.nullspace

    @property
    def tracker(self) -> Any:
        return self.stage.tracker

    @property
    def enabled(self) -> bool:
        return self.stage.enabled

    @property
    def mode(self) -> str:
        return self.stage.mode

    @property
    def pass_through(self) -> int:
        return self.stage.pass_through

    @property
    def filtered(self) -> int:
        return self.stage.filtered

    @property
    def fallback_count(self) -> int:
        return self.stage.fallback_count

    # -- parameters ----------------------------------------------------------------------
    def _apply(self, changed: dict[str, Any]) -> None:
        self.stage.configure(changed)  # ValueError (with reasons) -> refused, nothing changed
        self._values = {**self._values, **changed}
        self._refresh_pose_subscriptions()

    def _refresh_pose_subscriptions(self) -> None:
        for name in self.tracker.names:
            if name not in self._pose_subs:
                self._pose_subs[name] = subscribe(
                    self,
                    PoseStampedCodec(BASE_FRAME),
                    f"~/obstacle_poses/{name}",
                    functools.partial(self._on_pose, name),
                    20,
                    self._fast,
                )

    # -- inputs --------------------------------------------------------------------------
    def _on_tau_ext(self, msg: JointStateSample) -> None:
        try:
            self._tau_ext = libfranka_sign(joint_vector(msg, "effort"))
        except MessageRejected as exc:
            self.get_logger().warning(f"external torque refused: {exc}", throttle_duration_sec=1.0)

    def _on_impedance_status(self, data: np.ndarray) -> None:
        if data.size >= 6 and np.all(np.isfinite(data[:6])):
            self._pose_error = -data[:6]  # dxi = xi_d - xi = -e

    def _on_pose(self, name: str, msg: PoseSample) -> None:
        try:
            pos, _ = pose_vectors(msg)
            self.stage.move_obstacle(name, pos, msg.stamp_ns)
        except (MessageRejected, KeyError) as exc:
            self.get_logger().warning(f"obstacle pose refused: {exc}", throttle_duration_sec=1.0)

    def _on_markers(self, msg: MarkerArray) -> None:
        for m in msg.markers:
            name = m.ns or f"marker_{m.id}"
            try:
                if m.action == Marker.DELETEALL:
                    self.tracker.clear()
                elif m.action == Marker.DELETE:
                    self.tracker.remove(name)
                elif m.type == Marker.SPHERE:
                    c = np.array([m.pose.position.x, m.pose.position.y, m.pose.position.z])
                    r = 0.5 * float(m.scale.x)
                    if name in self.tracker.names and np.isclose(self.tracker_radius(name), r):
                        self.stage.move_obstacle(name, c, stamp_to_ns(m.header.stamp))
                    else:
                        self.tracker.set(Sphere(name, c, r))
                elif m.type == Marker.LINE_STRIP and len(m.points) == 2:
                    a = np.array([m.points[0].x, m.points[0].y, m.points[0].z])
                    b = np.array([m.points[1].x, m.points[1].y, m.points[1].z])
                    self.tracker.set(Capsule(name, a, b, 0.5 * float(m.scale.x)))
                else:
                    raise ValueError(f"marker type {m.type} is not SPHERE or a 2-point LINE_STRIP")
            except (ValueError, KeyError) as exc:
                self.get_logger().warning(
                    f"obstacle marker {name!r} refused: {exc}", throttle_duration_sec=1.0
                )
        self._refresh_pose_subscriptions()

    def tracker_radius(self, name: str) -> float:
        return next(o.radius for o in self.tracker.snapshot() if o.name == name)

    def destroy_node(self) -> None:
        if self._polled is not None:
            self._polled.destroy()
        super().destroy_node()

    def _hold_state(self, msg: JointStateSample) -> None:
        read = joint_state_or_refuse(msg, self.get_logger())
        if read is not None:
            self._states.append((msg.stamp_ns, *read))

    def _on_state(self, msg: JointStateSample) -> None:
        self._hold_state(msg)
        self._step_pending()

    def _retry_pending(self) -> None:
        assert self._polled is not None
        self._polled.drain()
        self._step_pending()
        if not self._pending:
            self._retry.cancel()

    def _step_pending(self) -> None:
        """Step every waiting nominal, oldest first, as long as its joint state is there."""
        while self._pending:
            nominal = self._pending[0]
            if self._state_for(nominal.stamp_ns) is None:
                break
            self._pending.popleft()
            self._step(nominal)

    def _state_for(self, stamp: int) -> tuple[np.ndarray, np.ndarray] | None:
        for s, q, dq in reversed(self._states):
            if s == stamp:
                return q, dq
        return None

    # -- the cycle -------------------------------------------------------------------------
    def _on_nominal(self, msg: JointStateSample) -> None:
        if self._polled is not None:
            self._polled.drain()
            if self._pending:  # older nominals still wait for their state: keep the order
                self._pending.append(msg)
                self._step_pending()
                return
        self._step(msg)

    def _step(self, msg: JointStateSample) -> None:
        t0 = time.perf_counter()
        try:
            tau_nom = joint_vector(msg, "effort")
        except MessageRejected as exc:
            self.get_logger().warning(f"nominal torque refused: {exc}", throttle_duration_sec=1.0)
            return
        stamp = msg.stamp_ns
        if stamp == self._last_stamp:  # a lockstep resend: the same answer, the filter does not advance
            self.pub_cmd.publish(stamp, effort=self._last_tau)
            return
        q = dq = None
        if self.stage.needs_state:
            state = self._state_for(stamp)
            if state is None:
                self._pending.append(msg)  # its joint state has not arrived yet
                if self._polled is not None:
                    self._retry.reset()
                return
            q, dq = state
        out = self.stage.step(SafetyFilterInput(stamp, tau_nom, q, dq, self._tau_ext, self._pose_error))
        self.pub_cmd.publish(stamp, effort=out.tau)
        self._last_stamp, self._last_tau = stamp, out.tau
        self._last_h_min = out.h_min
        self._cycle += 1
        if self._cycle % 200 == 1:  # ~/state is made only while someone listens (re-checked every 200)
            self._state_listened = self.pub_state.get_subscription_count() > 0
        if self._state_listened:
            self.pub_state.publish(out.state)
        self.step_times.append(time.perf_counter() - t0)
        if q is None:
            return
        if out.fallback and out.qp_status != self._last_qp_status:
            self._publish_status(force=True)
        self._last_qp_status = out.qp_status
        self._maybe_publish_markers(out)

    def _maybe_publish_markers(self, out: SafetyFilterOutput) -> None:
        """Obstacle shells every ``marker_rate`` of simulated time, only while someone listens."""
        stamp = out.stamp_ns
        if not self._marker_period_ns or stamp < self._next_marker_ns:
            return
        self._next_marker_ns = stamp + self._marker_period_ns
        if not self.pub_markers.get_subscription_count():
            return
        margin = float(self._values["safety_distance"])
        state = "fallback" if out.fallback else "active" if out.active else "inactive"
        msg = safety_markers(out.obstacles, BASE_FRAME, margin, state)
        sec, nanosec = divmod(stamp, 1_000_000_000)
        for m in msg.markers:
            m.header.stamp.sec, m.header.stamp.nanosec = sec, nanosec
        self.pub_markers.publish(msg)

    # -- outputs ---------------------------------------------------------------------------
    def _publish_status(self, force: bool = False) -> None:
        msg = DiagnosticStatus()
        msg.name = self.get_name()
        msg.hardware_id = "pandahrc safety filter"
        count = self.fallback_count
        msg.level = DiagnosticStatus.WARN if count else DiagnosticStatus.OK
        msg.message = f"{self.mode}, {'enabled' if self.enabled else 'disabled'}, fallbacks {count}"
        reasons = self.stage.fallback_reasons
        values = {
            "enabled": str(self.enabled).lower(),
            "mode": self.mode,
            "fallback_count": str(count),
            "fallback_reasons": ";".join(f"{k}:{v}" for k, v in reasons.items()),
            "last_qp_status": self._last_qp_status,
            "h_min": f"{self._last_h_min:.6g}",
            "obstacles": ",".join(self.tracker.names),
            "filtered_commands": str(self.filtered),
            "pass_through_commands": str(self.pass_through),
        }
        msg.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        self.pub_status.publish(msg)


def main(args: list[str] | None = None) -> None:
    from pandahrc.nodes.composition import run_single

    run_single(CbfSafetyFilterNode, args)


__all__ = ["CbfSafetyFilterNode", "PARAMETERS", "QP_STATUS_CODES", "STATE_LABELS", "main"]
