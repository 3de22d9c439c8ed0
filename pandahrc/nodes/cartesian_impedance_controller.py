"""``cartesian_impedance_controller``: franka's Cartesian impedance example as a node.

Subscribes ``/joint_states``; answers every state with a torque command stamped like it
(lockstep-ready), computed by :class:`pandahrc.control.CartesianImpedance`.

Targets: ``~/equilibrium_pose`` (PoseStamped, smoothed per cycle with ``equilibrium_filter``
as franka's 0.005 filter) and ``~/reference_trajectory`` (nav_msgs/Path: pose i holds from its
stamp, sim time; a time-indexed reference for Papers III-VI; overrides the equilibrium while
the current time is inside it). Parameters: see :data:`PARAMETERS`; invalid values are
refused with a reason and nothing changes.
"""

from __future__ import annotations

import bisect
import time
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from pandahrc.control.cartesian_impedance import CartesianImpedance, ImpedanceGains, ImpedanceInputs
from pandahrc.control.orientation import quat_from_matrix
from pandahrc.model.dynamics import RobotModel
from pandahrc.nodes.hardware_node import STATE_QOS, write_step_stats
from pandahrc.ros import topics
from pandahrc.ros.conventions import (
    MessageRejected,
    fill_joint_state,
    joint_state_or_refuse,
    new_joint_state,
    pose_vectors,
    stamp_to_ns,
)
from pandahrc.ros.parameters import ParameterSpec, declare_parameters, finite_array, finite_in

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
        "q_nullspace", [], "null-space posture (7) [rad]; empty = q at start", finite_array((0, 7))
    ),
    ParameterSpec("delta_tau_max", 1.0, "torque change limit per 1 ms cycle [Nm]", finite_in(0.0, 10.0)),
    ParameterSpec(
        "stats_file", "", "on shutdown, write per-step compute-time statistics (JSON) here", read_only=True
    ),
    ParameterSpec(
        "equilibrium_filter",
        0.005,
        "per-cycle smoothing of equilibrium jumps (1 = none)",
        finite_in(1e-4, 1.0),
    ),
)


def _gains_from(values: dict[str, Any]) -> ImpedanceGains:
    K = np.asarray(values["stiffness"], dtype=float)
    if K.size == 0:
        K = np.array(
            [values["translational_stiffness"]] * 3 + [values["rotational_stiffness"]] * 3, dtype=float
        )
    D = np.asarray(values["damping"], dtype=float)
    return ImpedanceGains(
        stiffness=K,
        damping=None if D.size == 0 else D,
        nullspace_stiffness=float(values["nullspace_stiffness"]),
        delta_tau_max=float(values["delta_tau_max"]),
    )


class CartesianImpedanceControllerNode(Node):
    def __init__(self, name: str = "cartesian_impedance_controller", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self._values = declare_parameters(self, PARAMETERS, self._apply)
        self.model = RobotModel()
        self.law = CartesianImpedance(_gains_from(self._values))
        self.filter = float(self._values["equilibrium_filter"])
        self._q_ns: np.ndarray | None = (
            np.asarray(self._values["q_nullspace"], dtype=float) if len(self._values["q_nullspace"]) else None
        )
        self._started = False
        self._target_p: np.ndarray | None = None
        self._target_q: np.ndarray | None = None
        self._goal_p: np.ndarray | None = None
        self._goal_q: np.ndarray | None = None
        self._ref_times: list[int] = []
        self._ref_poses: list[tuple[np.ndarray, np.ndarray]] = []
        self.step_times: list[float] = []
        self._cycle = 0
        self._status_listened = False

        self.pub = self.create_publisher(JointState, topics.TORQUE_COMMAND, STATE_QOS)
        self.pub_status = self.create_publisher(Float64MultiArray, "~/status", STATE_QOS)
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_state, STATE_QOS)
        self.create_subscription(PoseStamped, "~/equilibrium_pose", self._on_equilibrium, 20)
        self.create_subscription(Path, "~/reference_trajectory", self._on_reference, 5)
        self._cmd = new_joint_state()
        self._status = Float64MultiArray()
        self._status.layout.dim = [
            MultiArrayDimension(
                label="e_x,e_y,e_z,e_rx,e_ry,e_rz,F_x,F_y,F_z,M_x,M_y,M_z", size=12, stride=12
            )
        ]

    # -- parameters ----------------------------------------------------------------------
    def _apply(self, changed: dict[str, Any]) -> None:
        values = {**self._values, **changed}
        gains = _gains_from(values)  # raises ValueError on inconsistent combinations
        if gains.damping is not None and np.asarray(gains.damping).shape != (6,):
            raise ValueError("damping needs 6 values")
        self._values = values
        self.law.gains = gains
        self.filter = float(values["equilibrium_filter"])
        if "q_nullspace" in changed:
            q = np.asarray(values["q_nullspace"], dtype=float)
            self._q_ns = q if q.size else None

    # -- inputs ----------------------------------------------------------------------
    def _on_equilibrium(self, msg: PoseStamped) -> None:
        try:
            self._goal_p, self._goal_q = pose_vectors(msg)
        except MessageRejected as exc:
            self.get_logger().warning(f"equilibrium pose refused: {exc}", throttle_duration_sec=1.0)

    def _on_reference(self, msg: Path) -> None:
        times, poses = [], []
        try:
            for ps in msg.poses:
                times.append(stamp_to_ns(ps.header.stamp))
                poses.append(pose_vectors(ps))
        except MessageRejected as exc:
            self.get_logger().warning(f"reference trajectory refused: {exc}")
            return
        if any(b < a for a, b in zip(times, times[1:], strict=False)):
            self.get_logger().warning("reference trajectory refused: stamps must not decrease")
            return
        self._ref_times, self._ref_poses = times, poses

    def _reference_at(self, t_ns: int) -> tuple[np.ndarray, np.ndarray] | None:
        if not self._ref_times or t_ns < self._ref_times[0]:
            return None
        i = bisect.bisect_right(self._ref_times, t_ns) - 1
        return self._ref_poses[i]

    # -- the cycle -----------------------------------------------------------------
    def _on_state(self, msg: JointState) -> None:
        t0 = time.perf_counter()
        read = joint_state_or_refuse(msg, self.get_logger())
        if read is None:
            return
        q, dq = read
        dyn = self.model.compute(q, dq)
        if not self._started:
            p0, q0 = dyn.position.copy(), quat_from_matrix(dyn.rotation)
            self._target_p, self._target_q = p0, q0
            self._goal_p = self._goal_p if self._goal_p is not None else p0.copy()
            self._goal_q = self._goal_q if self._goal_q is not None else q0.copy()
            self.law.reset(ImpedanceInputs(q, dq, dyn, p0, q0))
            self._started = True
        stamp = stamp_to_ns(msg.header.stamp)
        ref = self._reference_at(stamp)
        if ref is not None:
            self._target_p, self._target_q = ref[0].copy(), ref[1].copy()
        else:
            a = self.filter
            self._target_p = a * self._goal_p + (1 - a) * self._target_p
            qg = self._goal_q if np.dot(self._goal_q, self._target_q) >= 0 else -self._goal_q
            tq = a * qg + (1 - a) * self._target_q
            self._target_q = tq / np.linalg.norm(tq)
        out = self.law.compute(
            ImpedanceInputs(q, dq, dyn, self._target_p, self._target_q, q_nullspace=self._q_ns)
        )
        self._cmd.header.stamp = msg.header.stamp
        self.pub.publish(fill_joint_state(self._cmd, stamp, effort=out.tau))
        self._cycle += 1
        if self._cycle % 200 == 1:  # serialise ~/status only when someone listens
            self._status_listened = self.pub_status.get_subscription_count() > 0
        if self._status_listened:
            self._status.data = np.concatenate([out.error, out.force]).tolist()
            self.pub_status.publish(self._status)
        self.step_times.append(time.perf_counter() - t0)

    def destroy_node(self) -> None:
        if self._values.get("stats_file"):
            write_step_stats(str(self._values["stats_file"]), self.step_times)
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    from pandahrc.nodes.composition import run_single

    run_single(CartesianImpedanceControllerNode, args)
