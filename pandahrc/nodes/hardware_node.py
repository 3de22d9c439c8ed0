"""``hardware_node``: the simulated Panda behind franka_ros2-style topics.

Wraps :class:`pandahrc.plant.simulated_panda.SimulatedPanda`. Topics and services are
listed in :mod:`pandahrc.ros.topics` and the README.

Clock modes (parameter ``clock_mode``, read-only):

- ``lockstep``: simulated time. The node publishes state k, then steps the physics only once
  the command answering state k (``header.stamp`` equal to state k's stamp) has arrived
  (and, with ``wait_for_applied_wrench``, the applied wrench answering it). If no answer
  comes within ``resend_timeout`` s of wall time the same state is published again (lost
  messages during discovery cannot deadlock the loop). Same seed and inputs give the same
  joint-state stream bit for bit.
- ``realtime``: a wall-clock 1 kHz loop (:meth:`HardwareNode.realtime_tick`, paced by
  :func:`pandahrc.nodes.composition.spin_paced` in the executor's thread) with zero-order hold
  of the last command; cycles without a fresh command lower ``control_command_success_rate`` and 20 in
  a row trigger ``communication_constraints_violation``. Until the first command arrives the
  state is published every tick without stepping (libfranka's robot, too, is only read until
  a control loop starts), so a controller that is still being discovered costs no cycles.

Simulation controls (as mujoco_ros2_control offers them), realtime only: ``/hardware/pause``
(std_srvs/SetBool) freezes the plant (no step, no state published, so no cycle counts as missed;
``start_paused: true`` starts that way, so every node can join the domain before the robot moves);
``/hardware/step`` (std_srvs/Trigger) advances ``step_count`` cycles while paused, one per tick so
the controllers answer each; ``speed_factor`` (0.1-10) scales the tick rate, so simulated time runs
at that multiple of wall time. In lockstep all three are refused with the reason: time there
advances exactly as fast as the controllers answer.

Viewer (``viewer: true``): MuJoCo's passive viewer on this node's simulation
(:mod:`pandahrc.nodes.viewer`); the mouse pushes the robot (the push is the applied wrench, on the
ground-truth topics only), the overlay shows the classifier's label and the safety filter's h_min;
closing the window ends the node. Without a display the node refuses to start, with the reason.

Bad input: NaN/inf or wrong-length commands are refused with a logged reason (throttled),
counted in the status topic, and never applied.

Every reflex is logged as an error with its cause (:func:`pandahrc.plant.reflex.reflex_cause`:
the error names and the quantity over its limit), every recovery from one as info;
:meth:`HardwareNode.run_stats` counts both and keeps the latest reflex events.
"""

from __future__ import annotations

import hashlib
import os
import threading
import time
from collections import deque
from typing import Any

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger
from visualization_msgs.msg import MarkerArray

from pandahrc.model.description import load_description, viewer_urdf
from pandahrc.model.limits import PANDA_LIMITS, Q_READY
from pandahrc.nodes.process_settings import realtime_policy
from pandahrc.nodes.step_times import StepTimes
from pandahrc.nodes.viewer import KEY_HOME, KEY_RIGHT, KEY_SPACE, PassiveViewer, Push, display_problem
from pandahrc.plant.reflex import reflex_cause
from pandahrc.plant.robot_state import RobotMode, RobotState
from pandahrc.plant.sensing.profile import IDEAL, profile_names
from pandahrc.plant.simulated_panda import DT, DT_NS, CommandRejected, PlantConfig, SimulatedPanda
from pandahrc.ros import topics
from pandahrc.ros.codecs import (
    ClockCodec,
    JointStateCodec,
    JointStateSample,
    PoseStampedCodec,
    UInt8Codec,
    WrenchSample,
    WrenchStampedCodec,
)
from pandahrc.ros.conventions import BASE_FRAME, MessageRejected, joint_vector, libfranka_sign, wrench_vector
from pandahrc.ros.markers import cell_markers, scene_markers
from pandahrc.ros.parameters import (
    ParameterSpec,
    declare_parameters,
    finite_array,
    finite_in,
    integer_in,
    joint_positions,
    one_of,
    text,
)
from pandahrc.ros.transport import STATE_QOS, TRANSPORT_PARAMETER, Outlet, subscribe

REFLEX_EVENTS_KEPT = 100  # the latest reflexes (time, errors, cause) kept for the run summary
VIEW_PERIOD = 1.0 / 30.0
"""Wall time between two viewer frames [s]."""

_LOCKSTEP_REFUSAL = (
    "applies to clock_mode realtime only: in lockstep simulated time advances exactly as fast as the "
    "controllers answer (to hold it, stop answering)"
)


def _scene_from_parameter(text: str) -> dict[str, Any]:
    """``scene`` parameter: YAML text, or a path to a YAML file (a scenario file's ``scene`` block)."""
    if not text.strip():
        return {}
    if "\n" not in text and text.strip().endswith((".yaml", ".yml")):
        with open(text.strip()) as f:
            data = yaml.safe_load(f) or {}
        return dict(data.get("scene", data))
    data = yaml.safe_load(text) or {}
    if not isinstance(data, dict):
        raise ValueError("scene parameter must be a YAML mapping")
    return dict(data.get("scene", data))


def plant_config_from(values: dict[str, Any]) -> PlantConfig:
    """The simulated robot the hardware parameters ``values`` describe (the direct closed loop
    builds its plant with this too)."""
    return PlantConfig.from_mapping(
        {
            "q0": values["q0"],
            "seed": int(values["seed"]),
            "torque_noise_std": values["torque_noise_std"],
            "friction_model_scale": values["friction_model_scale"],
            "sensing": values.get("sensing", IDEAL),
            "observer_gain": values["observer_gain"],
            "observer_cutoff_hz": values["observer_cutoff_hz"],
            "torque_thresholds_upper": values["torque_thresholds_upper"],
            "force_thresholds_upper": values["force_thresholds_upper"],
            "realtime": values["clock_mode"] == "realtime",
        },
        scene=_scene_from_parameter(values["scene"]),
    )


PARAMETERS = (
    ParameterSpec(
        "clock_mode",
        "lockstep",
        "lockstep (simulated time) or realtime (wall clock 1 kHz)",
        one_of("lockstep", "realtime"),
        read_only=True,
    ),
    ParameterSpec(
        "seed",
        0,
        "seed of every random draw of the plant (noise, stiction)",
        integer_in(0, 2**31 - 1),
        read_only=True,
    ),
    ParameterSpec(
        "q0",
        Q_READY.tolist(),
        "initial joint angles [rad]",
        joint_positions(allow_empty=False),
        read_only=True,
    ),
    ParameterSpec(
        "scene", "", "scene YAML text or path (objects, payload, hold_joints)", text(), read_only=True
    ),
    ParameterSpec(
        "torque_noise_std", 0.02, "torque sensor noise std [Nm]", finite_in(0.0, 1.0), read_only=True
    ),
    ParameterSpec(
        "sensing",
        "ideal",
        "sensing profile of config/sensing/profiles.yaml (ideal: no sensing errors beyond the noise above)",
        one_of(*profile_names()),
        read_only=True,
    ),
    ParameterSpec(
        "friction_model_scale",
        0.9,
        "internal friction compensation / true friction",
        finite_in(0.0, 2.0),
        read_only=True,
    ),
    ParameterSpec(
        "observer_gain", 150.0, "momentum observer gain K_O [1/s]", finite_in(1.0, 2000.0), read_only=True
    ),
    ParameterSpec(
        "observer_cutoff_hz",
        100.0,
        "tau_ext_hat_filtered low-pass cutoff [Hz] (>=1000: off)",
        finite_in(0.1, 1000.0),
        read_only=True,
    ),
    ParameterSpec(
        "torque_thresholds_upper",
        [35.0, 35.0, 32.0, 30.0, 29.0, 27.0, 24.0],
        "external joint torque above which joint_reflex triggers [Nm]",
        finite_array(7, 5.0, 1000.0),
    ),
    ParameterSpec(
        "force_thresholds_upper",
        [40.0, 40.0, 40.0, 35.0, 35.0, 35.0],
        "external EE wrench above which cartesian_reflex triggers [N, Nm]",
        finite_array(6, 5.0, 1000.0),
    ),
    ParameterSpec(
        "wait_for_applied_wrench",
        False,
        "lockstep: also wait for an applied wrench answering each state",
        read_only=True,
    ),
    ParameterSpec("publish_ground_truth", True, "publish /ground_truth/* (evaluation only)"),
    ParameterSpec(
        "resend_timeout",
        0.05,
        "lockstep: republish the state after this wall time [s]",
        finite_in(0.001, 10.0),
    ),
    ParameterSpec(
        "autostart", True, "publish the first state at start-up (false: wait for start())", read_only=True
    ),
    ParameterSpec(
        "max_sim_time",
        0.0,
        "stop stepping once simulated time reaches this [s] (0: never)",
        finite_in(0.0, 1e7),
        read_only=True,
    ),
    ParameterSpec(
        "speed_factor",
        1.0,
        "realtime: simulated time per wall time (ticks at speed_factor kHz) [-] (lockstep: refused)",
        finite_in(0.1, 10.0),
    ),
    ParameterSpec(
        "start_paused",
        False,
        "realtime: start paused (no step, no state published) until /hardware/pause with data: false, "
        "so every node can join the domain before the robot moves (lockstep: refused)",
        read_only=True,
    ),
    ParameterSpec(
        "step_count",
        1,
        "realtime, paused: cycles one /hardware/step call advances [-]",
        integer_in(1, 1_000_000),
    ),
    ParameterSpec(
        "viewer",
        False,
        "open MuJoCo's passive viewer on the simulation (mouse pushes the robot; needs a display)",
        read_only=True,
    ),
    ParameterSpec(
        "safety_status_topic",
        "/cbf_safety_filter/status",
        "safety filter status (diagnostic_msgs/DiagnosticStatus, key h_min) shown in the viewer",
        text(4096),
        read_only=True,
    ),
    ParameterSpec(
        "stats_file",
        "",
        "on shutdown, write per-step compute-time statistics (JSON) here",
        text(4096),
        read_only=True,
    ),
    ParameterSpec(
        "spin_margin",
        0.0,
        "realtime: wait for callbacks until this long before each tick, then poll without sleeping "
        "[s] (0: only wait, the choice under SCHED_FIFO and where more busy processes than cores "
        "share the machine; 0.001: always poll, refused under SCHED_FIFO on one CPU)",
        finite_in(0.0, 0.001),
        read_only=True,
    ),
    ParameterSpec(
        "status_rate", 100.0, "status topic rate [Hz] (plus on every mode change)", finite_in(0.1, 1000.0)
    ),
    ParameterSpec(
        "marker_rate",
        30.0,
        "~/markers rate (scene, force arrows, contact colour) [Hz of simulated time] (0: off)",
        finite_in(0.0, 1000.0),
        read_only=True,
    ),
    ParameterSpec(
        "contact_state_topic",
        "/contact_classifier/state",
        "classifier state (std_msgs/UInt8) that colours the contact marker",
        text(4096),
        read_only=True,
    ),
    TRANSPORT_PARAMETER,
)


class HardwareNode(Node):
    """The robot. Real-time path: ``_on_command`` (lockstep) or ``_realtime_loop``."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("hardware", **kwargs)
        p = declare_parameters(self, PARAMETERS, self._apply_parameters)
        self.clock_mode = p["clock_mode"]
        self.spin_margin = float(p["spin_margin"])
        if self.clock_mode == "realtime" and self.spin_margin > 0.0:
            self._check_polling_is_safe()
        plant_cfg = plant_config_from(p)
        self.plant = SimulatedPanda(plant_cfg)
        self.publish_ground_truth = bool(p["publish_ground_truth"])
        self.wait_for_wrench = bool(p["wait_for_applied_wrench"])
        self.resend_timeout = float(p["resend_timeout"])
        self.status_every = max(1, int(round(1000.0 / float(p["status_rate"]))))
        self.max_sim_ns = int(round(float(p["max_sim_time"]) * 1e9))
        self.stats_file = str(p["stats_file"])
        if self.clock_mode == "lockstep" and float(p["speed_factor"]) != 1.0:
            raise ValueError(f"parameter 'speed_factor' {_LOCKSTEP_REFUSAL}")
        self.speed_factor = float(p["speed_factor"])
        self.step_count = int(p["step_count"])
        if self.clock_mode == "lockstep" and bool(p["start_paused"]):
            raise ValueError(f"parameter 'start_paused' {_LOCKSTEP_REFUSAL}")
        self.paused = bool(p["start_paused"])
        self.steps_left = 0  # cycles still to run while paused (/hardware/step)
        self.finished = False
        self.cycles = 0  # stepped cycles
        self.states_published = 0  # state publications incl. lockstep resends of an unanswered state
        self.fresh_cycles = 0  # stepped cycles that had a fresh command
        self.cycles_skipped = 0  # realtime: cycles not run because this node's tick came late
        self.late_ticks = 0  # realtime: ticks that came too late to catch up (spin_paced)
        self.wall_start: float | None = None  # perf_counter at the first step
        self.wall_end: float | None = None  # perf_counter when max_sim_time was reached
        self._digest = hashlib.sha256()
        self._digested_ns = -1
        self.rejected = 0
        self._lock = threading.Lock()

        fast = p["transport"] == "fast"

        def outlet(codec: Any, topic: str) -> Outlet:
            return Outlet(self, codec, topic, STATE_QOS, fast)

        self.pub_joint_states = outlet(JointStateCodec(7, 7, 7), topics.JOINT_STATES)
        self.pub_tau_ext = outlet(JointStateCodec(0, 0, 7), topics.EXTERNAL_JOINT_TORQUES)
        self.pub_wrench = outlet(WrenchStampedCodec(BASE_FRAME), topics.EXTERNAL_WRENCH)
        self.pub_pose = outlet(PoseStampedCodec(BASE_FRAME), topics.CURRENT_POSE)
        self.pub_desired = outlet(JointStateCodec(0, 7, 7), topics.DESIRED_JOINT_STATES)
        self.pub_clock = outlet(ClockCodec(), topics.CLOCK)
        self.pub_status = self.create_publisher(DiagnosticStatus, topics.HARDWARE_STATUS, STATE_QOS)
        # as robot_state_publisher offers it: a late viewer still gets the one message
        latched = QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
        )
        self.pub_description = self.create_publisher(String, topics.ROBOT_DESCRIPTION, latched)
        self.pub_description.publish(String(data=viewer_urdf(load_description())))
        self.pub_markers = self.create_publisher(MarkerArray, topics.HARDWARE_MARKERS, 10)
        self._scene_markers = scene_markers(self.plant.config.scene, BASE_FRAME)
        self._marker_period_ns = (
            int(round(1e9 / float(p["marker_rate"]))) if float(p["marker_rate"]) > 0 else 0
        )
        self._next_marker_ns = 0
        self.contact_state: int | None = None  # last classifier state heard
        self.pub_gt_tau = outlet(JointStateCodec(0, 0, 7), topics.GT_EXTERNAL_JOINT_TORQUES)
        self.pub_gt_applied = outlet(WrenchStampedCodec(BASE_FRAME), topics.GT_APPLIED_WRENCH)
        self.pub_gt_contact = outlet(WrenchStampedCodec(BASE_FRAME), topics.GT_CONTACT_WRENCH)
        self.pub_gt_friction = outlet(JointStateCodec(0, 0, 7), topics.GT_FRICTION_TORQUES)

        def inlet(codec: Any, topic: str, callback: Any) -> None:
            subscribe(self, codec, topic, callback, STATE_QOS, fast, self._refuse)

        inlet(JointStateCodec(0, 0, 7), topics.TORQUE_COMMAND, self._on_torque)
        inlet(JointStateCodec(0, 7, 0), topics.VELOCITY_COMMAND, self._on_velocity)
        inlet(WrenchStampedCodec("panda_hand"), topics.APPLIED_WRENCH, self._on_wrench)
        if self._marker_period_ns:
            inlet(UInt8Codec(), str(p["contact_state_topic"]), self._on_contact_state)
        self.create_service(Trigger, topics.ERROR_RECOVERY, self._on_error_recovery)
        self.create_service(SetBool, topics.USER_STOP, self._on_user_stop)
        self.create_service(SetBool, topics.PAUSE, self._on_pause)
        self.create_service(Trigger, topics.STEP, self._on_step)

        self._pending_command = False
        self._pending_fresh = False
        self._pending_wrench = False
        self._last_mode = self.plant.mode
        self.reflex_count = 0  # reflexes entered and left (error_recovery) in this run
        self.recovery_count = 0
        self.reflex_events: deque[dict[str, Any]] = deque(maxlen=REFLEX_EVENTS_KEPT)
        self._cycle = 0
        self._listeners_tick = -1  # the cycle of the last _refresh_listeners (none yet)
        self._last_publish_wall = time.monotonic()
        self.step_times = StepTimes()  # per-step compute time [s] (bench)
        self._refresh_listeners()
        self._started = False
        self._fresh = False
        self.viewer: PassiveViewer | None = None
        self.h_min: float | None = None  # newest safety filter h_min heard (viewer overlay)
        self._next_view = 0.0
        self._push: Push | None = None  # the mouse wrench applied to the plant now
        if p["viewer"]:
            self._open_viewer(str(p["contact_state_topic"]), str(p["safety_status_topic"]), fast)
        if p["autostart"]:
            self.start()

    def start(self) -> None:
        """Publish the first state (lockstep) or start the 1 kHz thread (realtime). Idempotent."""
        if self._started:
            return
        self._started = True
        self._publish_state(self.plant.state)
        if self.clock_mode == "lockstep":
            self.create_timer(self.resend_timeout, self._resend_if_stalled)

    @property
    def paced(self) -> bool:
        """True in real-time mode: the executor loop must call :meth:`realtime_tick` at 1 kHz."""
        return self.clock_mode == "realtime"

    def _open_viewer(self, contact_topic: str, safety_topic: str, fast: bool) -> None:
        reason = display_problem()
        if reason:
            raise ValueError(f"parameter 'viewer': {reason}")
        if not self._marker_period_ns:  # the overlay's label comes with the contact state subscription
            subscribe(
                self, UInt8Codec(), contact_topic, self._on_contact_state, STATE_QOS, fast, self._refuse
            )
        self.create_subscription(DiagnosticStatus, safety_topic, self._on_safety_status, 10)
        bodies = [self.plant.mj_model.body(i).name for i in self.plant.scene.robot_body_ids]
        self.viewer = PassiveViewer(self.plant.mj_model, bodies)

    def _on_safety_status(self, msg: DiagnosticStatus) -> None:
        for kv in msg.values:
            if kv.key == "h_min":
                try:
                    self.h_min = float(kv.value)
                except ValueError:
                    self.h_min = None

    def overlay(self) -> list[tuple[str, str]]:
        """The viewer's text rows: what the classifier and the filter say, forces, time, mode, keys."""
        s = self.plant.state
        label = {None: "-", 0: "free", 1: "collision", 2: "cooperation"}.get(self.contact_state, "?")
        h = "-" if self.h_min is None or not np.isfinite(self.h_min) else f"{self.h_min:.3f}"
        push = self._push
        mode = self.plant.mode.name.lower() + (" (paused)" if self.paused else "")
        speed = self.speed_factor
        return [
            ("contact (classifier)", label),
            ("h_min (safety filter)", h),
            ("|F| estimated [N]", f"{np.linalg.norm(s.wrench_ext_hat[:3]):.1f}"),
            ("|F| mouse [N]", f"{np.linalg.norm(push.force):.1f} on {push.body}" if push else "0"),
            ("t [s]", f"{s.time_ns * 1e-9:.3f}" + (f" (x{speed:g})" if speed != 1 else "")),
            ("robot", mode),
            ("keys", "space pause, right step, Home recover"),
        ]

    def _view(self) -> None:
        """Show the simulation, pass the mouse's push to the plant, act on keys (about 30 Hz of wall time)."""
        viewer = self.viewer
        if viewer is None:
            return
        now = time.monotonic()
        if now < self._next_view:
            return
        self._next_view = now + VIEW_PERIOD
        if not viewer.running:
            self.viewer = None
            self.finished = True
            self.get_logger().info("viewer closed: stopping")
            self.context.try_shutdown()
            return
        previous = self._push
        push = self._push = viewer.show(self.plant.mj_data, self.overlay())
        if previous is not None and (push is None or push.body != previous.body):
            self.plant.apply_wrench(previous.body, np.zeros(3), np.zeros(3))
        if push is not None:
            self.plant.apply_wrench(push.body, push.force, push.torque)
        for key in viewer.pending_keys():
            self._on_viewer_key(key)

    def _on_viewer_key(self, key: int) -> None:
        if key == KEY_HOME:
            ok, message = self.plant.error_recovery()
            self.get_logger().info(f"error_recovery: {message}")
            self._publish_status(self.plant.state, force=True)
        elif self.clock_mode == "realtime" and key == KEY_SPACE:
            self.paused, self.steps_left = not self.paused, 0
            self._publish_status(self.plant.state, force=True)
        elif self.clock_mode == "realtime" and key == KEY_RIGHT and self.paused:
            self.steps_left += 1

    @property
    def tick_period(self) -> float:
        """Wall time between two :meth:`realtime_tick` calls [s]: one 1 ms cycle / ``speed_factor``."""
        return DT / self.speed_factor

    def answered(self) -> bool:
        """Realtime: a valid command has arrived since the last tick (the pacing's cue to go on
        when it is catching up)."""
        return self._fresh

    def skip_cycles(self, n: int) -> None:
        """``n`` cycles this node's tick was too late for are not run (called by
        :func:`~pandahrc.nodes.composition.spin_paced`): counted while a controller is connected,
        with a throttled warning, since they slow simulated time, not the controller."""
        if not self.cycles or self.paused or self.finished:
            return
        self.late_ticks += 1
        self.cycles_skipped += n
        self.get_logger().warning(
            f"simulator late: {n} cycles not run ({self.cycles_skipped} in all, simulated time "
            "falls behind the wall clock by as much); the machine is too busy for this rate",
            throttle_duration_sec=10.0,
        )

    def run_stats(self) -> dict[str, Any]:
        """Sim time, stepping wall time, real-time factor and the fraction of fresh-command cycles."""
        wall = None
        if self.wall_start is not None:
            wall = (self.wall_end or time.perf_counter()) - self.wall_start
        sim = self.plant.time_ns * 1e-9
        return {
            "sim_time": sim,
            "wall_time_stepping": wall,
            "real_time_factor": sim / wall if wall else None,
            "cycles": self.cycles,
            "success_rate_overall": self.fresh_cycles / self.cycles if self.cycles else None,
            "late_ticks": self.late_ticks,
            "cycles_skipped": self.cycles_skipped,
            "control_command_success_rate": self.plant.state.control_command_success_rate,
            "reflex_errors": sorted({e for event in self.reflex_events for e in event["errors"]}),
            "robot_mode": self.plant.mode.name.lower(),
            "ended_in_reflex": self.plant.mode == RobotMode.REFLEX,
            "reflexes": self.reflex_count,
            "recoveries": self.recovery_count,
            "reflex_events": list(self.reflex_events),
        }

    def digest(self) -> str:
        """sha256 of the joint-state stream (q, dq, tau_J of every stepped state, in order)."""
        return self._digest.hexdigest()

    # -- parameters ------------------------------------------------------------------
    def _check_polling_is_safe(self) -> None:
        """A loop that polls between ticks under ``SCHED_FIFO`` on one CPU keeps this process's
        own DDS threads (same policy and priority, which FIFO never time-slices) off that CPU: no
        command would ever be taken. Refused with the reason; on more CPUs, a warning."""
        policy = realtime_policy()
        if policy is None:
            return
        if len(os.sched_getaffinity(0)) == 1:
            raise ValueError(
                f"parameter 'spin_margin' {self.spin_margin} polls without sleeping, and this process runs "
                f"{policy} on one CPU: its DDS threads would never run and no command would arrive "
                "(set spin_margin:=0, or give the process more CPUs)"
            )
        self.get_logger().warning(
            f"spin_margin {self.spin_margin} polls between ticks under {policy}: the poll keeps a CPU "
            "from this process's DDS threads and the other real-time processes (spin_margin:=0 only waits)"
        )

    def _apply_parameters(self, changed: dict[str, Any]) -> None:
        cfg = self.plant.config if hasattr(self, "plant") else None
        if cfg is None:
            return
        if "torque_thresholds_upper" in changed:
            cfg.torque_thresholds_upper = np.asarray(changed["torque_thresholds_upper"], dtype=float)
        if "force_thresholds_upper" in changed:
            cfg.force_thresholds_upper = np.asarray(changed["force_thresholds_upper"], dtype=float)
        if "publish_ground_truth" in changed:
            self.publish_ground_truth = bool(changed["publish_ground_truth"])
        if "resend_timeout" in changed:
            self.resend_timeout = float(changed["resend_timeout"])
        if "status_rate" in changed:
            self.status_every = max(1, int(round(1000.0 / float(changed["status_rate"]))))
        if "speed_factor" in changed:
            if self.clock_mode == "lockstep" and float(changed["speed_factor"]) != self.speed_factor:
                raise ValueError(f"speed_factor {_LOCKSTEP_REFUSAL}")
            self.speed_factor = float(changed["speed_factor"])
        if "step_count" in changed:
            self.step_count = int(changed["step_count"])

    # -- inputs ----------------------------------------------------------------------
    def _refuse(self, reason: str) -> None:
        self.rejected += 1
        self.get_logger().warning(f"refused: {reason}", throttle_duration_sec=1.0)

    def _on_torque(self, msg: JointStateSample) -> None:
        self._on_command("torque", msg, "effort")

    def _on_velocity(self, msg: JointStateSample) -> None:
        self._on_command("velocity", msg, "velocity")

    def _on_command(self, interface: str, msg: JointStateSample, field: str) -> None:
        stamp = msg.stamp_ns
        with self._lock:
            if self.clock_mode == "lockstep" and stamp != self.plant.time_ns:
                return  # a stale or duplicate answer
            try:
                self.plant.submit(interface, joint_vector(msg, field), stamp)
            except (MessageRejected, CommandRejected) as exc:
                self._refuse(str(exc))
                if self.clock_mode == "lockstep":
                    # refused: the robot still advances, holding the last valid command
                    # (counted as a miss), so a misbehaving controller cannot freeze time
                    self._pending_command, self._pending_fresh = True, False
                    self._maybe_step()
                return
            if self.clock_mode == "lockstep":
                self._pending_command, self._pending_fresh = True, True
                self._maybe_step()
            else:
                self._fresh = True

    def _on_wrench(self, msg: WrenchSample) -> None:
        stamp = msg.stamp_ns
        with self._lock:
            if self.clock_mode == "lockstep" and self.wait_for_wrench and stamp != self.plant.time_ns:
                return
            try:
                w = wrench_vector(msg)
                self.plant.apply_wrench(msg.frame_id or "panda_hand", w[:3], w[3:])
            except (MessageRejected, CommandRejected) as exc:
                self._refuse(str(exc))
            if self.clock_mode == "lockstep" and self.wait_for_wrench:
                self._pending_wrench = True
                self._maybe_step()

    def _on_contact_state(self, state: int) -> None:
        self.contact_state = int(state)

    def _on_error_recovery(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._lock:
            ok, message = self.plant.error_recovery()
            if not ok:
                self.get_logger().warning(f"error recovery refused: {message}")
            self._publish_status(self.plant.state, force=True)
        response.success, response.message = ok, message
        return response

    def _on_user_stop(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        with self._lock:
            self.plant.set_user_stop(bool(request.data))
            self._publish_status(self.plant.state, force=True)
        response.success, response.message = True, f"user stop {'engaged' if request.data else 'released'}"
        return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        if self.clock_mode == "lockstep":
            response.success, response.message = False, f"pause {_LOCKSTEP_REFUSAL}"
            return response
        with self._lock:
            self.paused = bool(request.data)
            self.steps_left = 0
            self._publish_status(self.plant.state, force=True)
        t = self.plant.time_ns * 1e-9
        response.success, response.message = True, f"{'paused' if self.paused else 'running'} at t={t:.3f} s"
        return response

    def _on_step(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if self.clock_mode == "lockstep":
            response.success, response.message = False, f"step {_LOCKSTEP_REFUSAL}"
        elif not self.paused:
            response.success = False
            response.message = "step needs the simulation paused: call /hardware/pause with data: true first"
        else:
            with self._lock:
                self.steps_left += self.step_count
                target = self.plant.time_ns + self.steps_left * DT_NS
            response.success = True
            response.message = f"advancing {self.step_count} cycle(s), to t={target * 1e-9:.3f} s"
        return response

    # -- stepping --------------------------------------------------------------------
    def _maybe_step(self) -> None:
        """Lockstep: step once every awaited input for the current state has arrived."""
        if not self._pending_command:
            return
        if self.wait_for_wrench and not self._pending_wrench:
            return
        if self.finished:
            return
        self._pending_command = False
        self._pending_wrench = False
        t0 = time.perf_counter()
        if self.wall_start is None:
            self.wall_start = t0
        self.cycles += 1
        self.fresh_cycles += bool(self._pending_fresh)
        if self.viewer is not None:
            self._view()
        state = self.plant.step(fresh=self._pending_fresh)
        self._publish_state(state)
        self.step_times.append(time.perf_counter() - t0)
        if self.max_sim_ns and state.time_ns >= self.max_sim_ns:
            self.finished = True
            self.wall_end = time.perf_counter()

    def _resend_if_stalled(self) -> None:
        if self.finished:
            return
        with self._lock:
            if time.monotonic() - self._last_publish_wall >= self.resend_timeout:
                self._publish_state(self.plant.state)

    def realtime_tick(self) -> None:
        """One wall-clock 1 kHz cycle (real-time mode): ZOH of the last command, step, publish.

        Called by :func:`pandahrc.nodes.composition.spin_paced` from the executor's own thread,
        so controller callbacks and the physics never contend for the GIL.
        """
        if self.viewer is not None:
            self._view()
        if self.finished or not self._started:
            return
        requested = False  # a /hardware/step cycle: it steps even before any controller answered
        if self.paused:
            if not self.steps_left:
                return
            self.steps_left -= 1
            requested = True
        fresh, self._fresh = self._fresh, False
        if not (fresh or self.cycles or requested):
            self._publish_state(self.plant.state)  # no controller yet: the robot is only read
            return
        t0 = time.perf_counter()
        if self.wall_start is None:
            self.wall_start = t0
        self.cycles += 1
        self.fresh_cycles += bool(fresh)
        state = self.plant.step(fresh=fresh)
        self._publish_state(state)
        self.step_times.append(time.perf_counter() - t0)
        if self.max_sim_ns and state.time_ns >= self.max_sim_ns:
            self.finished = True
            self.wall_end = time.perf_counter()

    # -- outputs -------------------------------------------------------------------
    def _refresh_listeners(self) -> None:
        """Which optional topics have subscribers (re-checked every 200 cycles, ~2 us each; in
        lockstep every 200 ms of simulated time).

        A topic nobody subscribes to is not serialized; a new subscriber is served within 0.2 s
        of simulated time (discovery itself takes longer than that).
        """
        self._listened = {
            pub: pub.get_subscription_count() > 0
            for pub in (
                self.pub_clock,
                self.pub_tau_ext,
                self.pub_wrench,
                self.pub_pose,
                self.pub_desired,
                self.pub_gt_tau,
                self.pub_gt_applied,
                self.pub_gt_contact,
                self.pub_gt_friction,
            )
        }

    def _publish_state(self, s: RobotState) -> None:
        t = s.time_ns
        self._last_publish_wall = time.monotonic()
        if t != self._digested_ns:
            self._digested_ns = t
            self._digest.update(s.q.tobytes() + s.dq.tobytes() + s.tau_J.tobytes())
        # in lockstep by simulated time, so a resend (the same state again) does not move it
        tick = t // DT_NS if self.clock_mode == "lockstep" else self._cycle
        if tick % 200 == 0 and tick != self._listeners_tick:
            self._listeners_tick = tick
            self._refresh_listeners()
        on = self._listened
        if on[self.pub_clock]:
            self.pub_clock.publish(t)
        if on[self.pub_tau_ext]:
            self.pub_tau_ext.publish(t, effort=libfranka_sign(s.tau_ext_hat_filtered))
        if on[self.pub_wrench]:
            self.pub_wrench.publish(t, libfranka_sign(s.wrench_ext_hat))
        if on[self.pub_pose]:
            self.pub_pose.publish(t, s.ee_position, s.ee_quaternion)
        if on[self.pub_desired]:
            self.pub_desired.publish(t, velocity=s.dq_d, effort=s.tau_J_d)
        if self.publish_ground_truth:
            if on[self.pub_gt_tau]:
                self.pub_gt_tau.publish(t, effort=s.gt_tau_ext)
            if on[self.pub_gt_applied]:
                self.pub_gt_applied.publish(t, s.gt_applied_wrench)
            if on[self.pub_gt_contact]:
                self.pub_gt_contact.publish(t, s.gt_contact_wrench)
            if on[self.pub_gt_friction]:
                self.pub_gt_friction.publish(t, effort=s.gt_friction)
        self._publish_status(s)
        if self._marker_period_ns and t >= self._next_marker_ns:
            self._next_marker_ns = t + self._marker_period_ns
            if self.pub_markers.get_subscription_count():
                self._publish_markers(s)
        self.states_published += 1
        # joint states last: in lockstep this is what controllers answer
        self.pub_joint_states.publish(t, s.q, s.dq, s.tau_J)
        self._cycle += 1

    def _publish_markers(self, s: RobotState) -> None:
        """Scene, true and estimated force on the robot at the EE, contact colour (stamped sim time)."""
        true_force = (s.gt_applied_wrench + s.gt_contact_wrench)[:3]
        estimate = s.wrench_ext_hat[:3]
        contact = self.contact_state
        msg = cell_markers(self._scene_markers, BASE_FRAME, s.ee_position, true_force, estimate, contact)
        sec, nanosec = divmod(s.time_ns, 1_000_000_000)
        for m in msg.markers:
            m.header.stamp.sec, m.header.stamp.nanosec = sec, nanosec
        self.pub_markers.publish(msg)

    def _publish_status(self, s: RobotState, force: bool = False) -> None:
        mode = self.plant.mode
        if not force and mode == self._last_mode and self._cycle % self.status_every:
            return
        if mode != self._last_mode:
            self._log_mode_change(self._last_mode, mode, s)
        self._last_mode = mode
        msg = DiagnosticStatus()
        msg.name = "hardware"
        msg.hardware_id = "panda (simulated)"
        msg.level = DiagnosticStatus.ERROR if mode == RobotMode.REFLEX else DiagnosticStatus.OK
        msg.message = mode.name.lower()
        values = {
            "robot_mode": mode.name.lower(),
            "robot_mode_id": str(int(mode)),
            "control_command_success_rate": f"{s.control_command_success_rate:.4f}",
            "current_errors": ",".join(sorted(self.plant.current_errors)),
            "last_motion_errors": ",".join(sorted(self.plant.last_motion_errors)),
            "rejected_commands": str(self.rejected),
            "cycles": str(self.cycles),  # stepped cycles, and those with a fresh command (soak bench)
            "fresh_cycles": str(self.fresh_cycles),
            "cycles_skipped": str(self.cycles_skipped),  # realtime: the simulator came late
            "time": f"{s.time_ns // 1_000_000_000}.{s.time_ns % 1_000_000_000:09d}",
            "clock_mode": self.clock_mode,
            "paused": str(self.paused).lower(),
            "speed_factor": f"{self.speed_factor:g}",
        }
        msg.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        self.pub_status.publish(msg)

    def _log_mode_change(self, previous: RobotMode, mode: RobotMode, s: RobotState) -> None:
        """Every reflex with its cause (error log) and every way out of one (info log)."""
        t = s.time_ns * 1e-9
        if mode == RobotMode.REFLEX:
            cfg = self.plant.config
            cause = reflex_cause(
                self.plant.current_errors,
                s,
                self.plant.limits,
                cfg.torque_thresholds_upper,
                cfg.force_thresholds_upper,
                cfg.watchdog_cycles,
            )
            self.reflex_count += 1
            self.reflex_events.append(
                {"time": t, "errors": sorted(self.plant.current_errors), "cause": cause}
            )
            self.get_logger().error(f"reflex at t = {t:.3f} s: {cause}")
        elif previous == RobotMode.REFLEX:
            self.recovery_count += 1
            errors = ",".join(sorted(self.plant.last_motion_errors))
            self.get_logger().info(f"recovered from {errors} at t = {t:.3f} s: robot {mode.name.lower()}")
        elif RobotMode.USER_STOPPED in (previous, mode):
            self.get_logger().warning(
                f"robot {previous.name.lower()} -> {mode.name.lower()} at t = {t:.3f} s"
            )

    def destroy_node(self) -> None:
        if self.viewer is not None:
            self.viewer.close()
            self.viewer = None
        if self.stats_file:
            write_step_stats(self.stats_file, self.step_times, extra=self.run_stats())
        super().destroy_node()


def write_step_stats(
    path: str, step_times: StepTimes | list[float], extra: dict[str, Any] | None = None
) -> None:
    """Median/p99/max of per-step compute times [s] as JSON (used by ``pandahrc bench loop``)."""
    import json

    arr = np.asarray(step_times, dtype=float)
    stats = {
        "count": int(step_times.total if isinstance(step_times, StepTimes) else arr.size),
        "kept": int(arr.size),  # the statistics are of the latest STEP_TIMES_KEPT steps
        "median": float(np.median(arr)) if arr.size else None,
        "p99": float(np.percentile(arr, 99)) if arr.size else None,
        "max": float(arr.max()) if arr.size else None,
        **(extra or {}),
    }
    with open(path, "w") as f:
        json.dump(stats, f)


def main(args: list[str] | None = None) -> None:
    from pandahrc.nodes.composition import run_single

    run_single(HardwareNode, args)


__all__ = ["HardwareNode", "PANDA_LIMITS", "main"]
