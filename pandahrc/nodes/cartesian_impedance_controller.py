"""``cartesian_impedance_controller``: franka's Cartesian impedance example as a node.

Subscribes ``/joint_states``; answers every state with a torque command stamped like it
(lockstep-ready), computed by :class:`pandahrc.stages.cartesian_impedance.CartesianImpedanceStage`
(the law :class:`pandahrc.control.CartesianImpedance` with its target filter).

Targets: ``~/equilibrium_pose`` (PoseStamped, smoothed per cycle with ``equilibrium_filter``
as franka's 0.005 filter) and ``~/reference_trajectory`` (nav_msgs/Path: pose i holds from its
stamp, sim time; a time-indexed reference for Papers III-VI; overrides the equilibrium while
the current time is inside it). ``nullspace_motion_amplitude`` > 0 adds Paper I's stiction-
avoiding null-space oscillation (Eq. 18) to the posture task. Parameters: see
:data:`PARAMETERS`; invalid values are refused with a reason and nothing changes.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from nav_msgs.msg import Path
from rclpy.node import Node

from pandahrc.nodes.hardware_node import write_step_stats
from pandahrc.nodes.step_times import StepTimes
from pandahrc.ros import topics
from pandahrc.ros.codecs import (
    Float64MultiArrayCodec,
    JointStateCodec,
    JointStateSample,
    PoseSample,
    PoseStampedCodec,
    pose_sample,
)
from pandahrc.ros.conventions import BASE_FRAME, MessageRejected, joint_state_or_refuse, pose_vectors
from pandahrc.ros.parameters import (
    ParameterSpec,
    declare_parameters,
    finite_array,
    finite_in,
    joint_positions,
    one_of,
    text,
)
from pandahrc.ros.transport import STATE_QOS, TRANSPORT_PARAMETER, Outlet, subscribe
from pandahrc.stages.cartesian_impedance import CartesianImpedanceStage, JointStateInput

PARAMETERS = (
    ParameterSpec(
        "translational_stiffness",
        200.0,
        "K_t [N/m] (franka range 0-400; here 0-5000)",
        finite_in(0.0, 5000.0),
        float_range=(0.0, 5000.0),
    ),
    ParameterSpec(
        "rotational_stiffness", 10.0, "K_r [Nm/rad]", finite_in(0.0, 300.0), float_range=(0.0, 300.0)
    ),
    ParameterSpec(
        "stiffness",
        [],
        "full diagonal K (6) [N/m x3, Nm/rad x3]; overrides the two above",
        finite_array((0, 6), 0.0, 5000.0),
    ),
    ParameterSpec(
        "damping",
        [],
        "diagonal D (6) [Ns/m x3, Nms/rad x3]; empty = 2 sqrt(K)",
        finite_array((0, 6), 0.0, 1000.0),
    ),
    ParameterSpec(
        "nullspace_stiffness", 0.5, "k_n [Nm/rad]", finite_in(0.0, 100.0), float_range=(0.0, 100.0)
    ),
    ParameterSpec(
        "q_nullspace",
        [],
        "null-space posture (7) [rad]; empty = q at start",
        joint_positions(allow_empty=True),
    ),
    ParameterSpec("delta_tau_max", 1.0, "torque change limit per 1 ms cycle [Nm]", finite_in(0.0, 10.0)),
    ParameterSpec(
        "stats_file",
        "",
        "on shutdown, write per-step compute-time statistics (JSON) here",
        text(4096),
        read_only=True,
    ),
    ParameterSpec(
        "nullspace_pinv_damping",
        0.2,
        "lambda of the damped J^T pseudo-inverse in the null-space projector (franka: 0.2; "
        "0 = exact, no posture torque leaks into the task)",
        finite_in(0.0, 1.0),
    ),
    ParameterSpec(
        "nullspace_motion_amplitude",
        0.0,
        "Paper I Eq. 18 alpha [rad/s]: null-space oscillation against joint stiction; 0 = off",
        finite_in(0.0, 1.0),
        float_range=(0.0, 1.0),
    ),
    ParameterSpec(
        "nullspace_motion_period", 1.0, "Paper I Eq. 18 T [s] (Exp. 1: 1 s)", finite_in(0.05, 100.0)
    ),
    ParameterSpec(
        "nullspace_target",
        "posture",
        "posture (franka: q_nullspace, or q at start) | mid_range (Paper V Eq. 15 toward q_D of Eq. 16 "
        "for the target pose, task force decoupled: the null-space safety filter's nominal)",
        one_of("posture", "mid_range"),
    ),
    ParameterSpec("nullspace_damping", -1.0, "d_n [Nm s/rad]; < 0 = 2 sqrt(k_n)", finite_in(-1.0, 1000.0)),
    ParameterSpec(
        "nullspace_ramp",
        [],
        "mid_range: k_n ramps in (raised cosine) from t0 over T: [t0, T] [s of sim time]; empty = none",
        finite_array((0, 2), 0.0, 1e4),
    ),
    ParameterSpec(
        "equilibrium_filter",
        0.005,
        "per-cycle smoothing of equilibrium jumps (1 = none)",
        finite_in(1e-4, 1.0),
    ),
    TRANSPORT_PARAMETER,
)


class CartesianImpedanceControllerNode(Node):
    """Subscribe, :meth:`CartesianImpedanceStage.step`, publish; parameters go to the stage."""

    def __init__(self, name: str = "cartesian_impedance_controller", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self._values = declare_parameters(self, PARAMETERS, self._apply)
        self.stage = CartesianImpedanceStage(self._values)
        self.step_times = StepTimes()
        self._cycle = 0
        self._status_listened = False
        self._last: Any = None  # the last command (answers a resent state again)

        fast = self._values["transport"] == "fast"
        self.pub = Outlet(self, JointStateCodec(0, 0, 7), topics.TORQUE_COMMAND, STATE_QOS, fast)
        self.pub_status = Outlet(
            self, Float64MultiArrayCodec(12, topics.IMPEDANCE_STATUS_LAYOUT), "~/status", STATE_QOS, fast
        )
        subscribe(self, JointStateCodec(7, 7, 7), topics.JOINT_STATES, self._on_state, STATE_QOS, fast)
        subscribe(self, PoseStampedCodec(BASE_FRAME), "~/equilibrium_pose", self._on_equilibrium, 20, fast)
        self.create_subscription(Path, "~/reference_trajectory", self._on_reference, 5)

    @property
    def law(self) -> Any:
        """The stage's control law (gains, pseudo-inverse damping)."""
        return self.stage.law

    # -- parameters ----------------------------------------------------------------------
    def _apply(self, changed: dict[str, Any]) -> None:
        if hasattr(self, "stage"):
            self.stage.configure(changed)  # raises ValueError on inconsistent combinations
        self._values = {**self._values, **changed}

    # -- inputs ----------------------------------------------------------------------
    def _on_equilibrium(self, msg: PoseSample) -> None:
        try:
            self.stage.set_goal(*pose_vectors(msg))
        except MessageRejected as exc:
            self.get_logger().warning(f"equilibrium pose refused: {exc}", throttle_duration_sec=1.0)

    def _on_reference(self, msg: Path) -> None:
        times, poses = [], []
        try:
            for ps in msg.poses:
                sample = pose_sample(ps)
                times.append(sample.stamp_ns)
                poses.append(pose_vectors(sample))
            self.stage.set_reference(times, poses)
        except (MessageRejected, ValueError) as exc:
            self.get_logger().warning(f"reference trajectory refused: {exc}")

    # -- the cycle -----------------------------------------------------------------
    def _on_state(self, msg: JointStateSample) -> None:
        t0 = time.perf_counter()
        read = joint_state_or_refuse(msg, self.get_logger())
        if read is None:
            return
        if self._last is not None and msg.stamp_ns == self._last.stamp_ns:
            self.pub.publish(self._last.stamp_ns, effort=self._last.tau)  # a lockstep resend: same answer
            return
        out = self._last = self.stage.step(JointStateInput(msg.stamp_ns, *read))
        self.pub.publish(out.stamp_ns, effort=out.tau)
        self._cycle += 1
        if self._cycle % 200 == 1:  # serialise ~/status only when someone listens
            self._status_listened = self.pub_status.get_subscription_count() > 0
        if self._status_listened:
            self.pub_status.publish(np.concatenate([out.error, out.force]))
        self.step_times.append(time.perf_counter() - t0)

    def destroy_node(self) -> None:
        if self._values.get("stats_file"):
            write_step_stats(str(self._values["stats_file"]), list(self.step_times))
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    from pandahrc.nodes.composition import run_single

    run_single(CartesianImpedanceControllerNode, args)
