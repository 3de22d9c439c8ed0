"""What the simulated robot reports each cycle, and its modes and errors (franka names)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np


class RobotMode(IntEnum):
    """libfranka ``RobotMode`` / ``franka_msgs/FrankaState.robot_mode`` constants."""

    OTHER = 0
    IDLE = 1
    MOVE = 2
    GUIDING = 3
    REFLEX = 4
    USER_STOPPED = 5
    AUTOMATIC_ERROR_RECOVERY = 6


#: Error names, as fields of ``franka_msgs/Errors``.
JOINT_POSITION_LIMITS_VIOLATION = "joint_position_limits_violation"
JOINT_VELOCITY_VIOLATION = "joint_velocity_violation"
JOINT_REFLEX = "joint_reflex"
CARTESIAN_REFLEX = "cartesian_reflex"
COMMUNICATION_CONSTRAINTS_VIOLATION = "communication_constraints_violation"


@dataclass
class RobotState:
    """One cycle of the robot. Torques/wrenches are ON the robot (algorithm sign), SI units."""

    time_ns: int
    q: np.ndarray
    dq: np.ndarray
    tau_J: np.ndarray  # measured link-side joint torque [Nm]
    tau_J_d: np.ndarray  # applied desired torque without gravity (after saturation/rate limit) [Nm]
    dq_d: np.ndarray  # last velocity command (velocity interface) [rad/s]
    tau_ext_hat_filtered: np.ndarray  # momentum-observer estimate, filtered [Nm]
    wrench_ext_hat: np.ndarray  # (6,) estimated external wrench at EE, base frame [N; Nm]
    ee_position: np.ndarray  # (3,) m
    ee_quaternion: np.ndarray  # (4,) [x, y, z, w]
    robot_mode: RobotMode
    current_errors: frozenset[str]
    last_motion_errors: frozenset[str]
    control_command_success_rate: float
    # ground truth, for evaluation only
    gt_tau_ext: np.ndarray = field(default_factory=lambda: np.zeros(7))
    gt_applied_wrench: np.ndarray = field(default_factory=lambda: np.zeros(6))  # about EE
    gt_contact_wrench: np.ndarray = field(default_factory=lambda: np.zeros(6))  # about EE
    gt_friction: np.ndarray = field(default_factory=lambda: np.zeros(7))
    gt_contact_bodies: tuple[tuple[str, str], ...] = ()  # (robot body, environment geom)

    @property
    def time(self) -> float:
        return self.time_ns * 1e-9
