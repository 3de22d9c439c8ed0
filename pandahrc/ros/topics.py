"""Every topic and service name of the suite, in one place (listed in the README).

Names follow franka_ros2 where an equivalent exists (``franka_robot_state_broadcaster``
convenience topics); commands carry a ``header.stamp`` equal to the stamp of the state they
answer, so the hardware node can run lockstep.
"""

# -- published by hardware_node -------------------------------------------------------
JOINT_STATES = "/joint_states"  # sensor_msgs/JointState: q [rad], dq [rad/s], effort = tau_J [Nm]
EXTERNAL_JOINT_TORQUES = "/franka_robot_state_broadcaster/external_joint_torques"
"""sensor_msgs/JointState, effort = tau_ext_hat_filtered [Nm], libfranka sign (robot on environment)."""
EXTERNAL_WRENCH = "/franka_robot_state_broadcaster/external_wrench_in_base_frame"
"""geometry_msgs/WrenchStamped at the EE, base frame, libfranka sign (robot on environment)."""
CURRENT_POSE = "/franka_robot_state_broadcaster/current_pose"  # geometry_msgs/PoseStamped (EE)
DESIRED_JOINT_STATES = "/franka_robot_state_broadcaster/desired_joint_states"
"""sensor_msgs/JointState: velocity = dq_d, effort = tau_J_d (applied torque w/o gravity) [Nm]."""
CLOCK = "/clock"  # rosgraph_msgs/Clock, simulated time
ROBOT_DESCRIPTION = "/robot_description"
"""std_msgs/String, transient-local: the URDF the plant simulates, meshes as file:// URLs (RViz, Foxglove)."""
HARDWARE_MARKERS = "/hardware/markers"
"""visualization_msgs/MarkerArray: scene objects, true and estimated force arrows, contact colour."""
HARDWARE_STATUS = "/hardware/status"
"""diagnostic_msgs/DiagnosticStatus: robot_mode, errors, control_command_success_rate (100 Hz + on change)."""

# -- ground truth (evaluation only; controllers must never subscribe) -----------------------
GROUND_TRUTH_NS = "/ground_truth"
GT_EXTERNAL_JOINT_TORQUES = GROUND_TRUTH_NS + "/external_joint_torques"  # JointState, force-on-robot sign
GT_APPLIED_WRENCH = GROUND_TRUTH_NS + "/applied_wrench"  # WrenchStamped, on robot, base frame, about EE
GT_CONTACT_WRENCH = GROUND_TRUTH_NS + "/contact_wrench"  # WrenchStamped, on robot, base frame, about EE
GT_FRICTION_TORQUES = GROUND_TRUTH_NS + "/friction_torques"  # JointState effort: true joint friction [Nm]

# -- accepted by hardware_node --------------------------------------------------------
TORQUE_COMMAND = "/hardware/torque_command"
"""sensor_msgs/JointState, effort = tau_d without gravity [Nm]; header.stamp = answered state."""
VELOCITY_COMMAND = "/hardware/velocity_command"
"""sensor_msgs/JointState, velocity = dq_d [rad/s]; header.stamp = answered state."""
APPLIED_WRENCH = "/hardware/applied_wrench"
"""geometry_msgs/WrenchStamped: frame_id = body name; force on the robot in the base frame,
torque about the body frame origin; header.stamp = answered state (lockstep)."""
ERROR_RECOVERY = "/hardware/error_recovery"  # std_srvs/Trigger
USER_STOP = "/hardware/user_stop"  # std_srvs/SetBool
PAUSE = "/hardware/pause"  # std_srvs/SetBool: realtime only, freeze / resume the simulation
STEP = "/hardware/step"  # std_srvs/Trigger: realtime, paused: advance ``step_count`` cycles

# -- cartesian_impedance_controller -------------------------------------------------------
IMPEDANCE_EQUILIBRIUM = "/cartesian_impedance_controller/equilibrium_pose"  # PoseStamped
IMPEDANCE_REFERENCE = "/cartesian_impedance_controller/reference_trajectory"
"""nav_msgs/Path: time-indexed EE reference; pose i is active from its header.stamp (sim time)."""
IMPEDANCE_STATUS = "/cartesian_impedance_controller/status"
"""std_msgs/Float64MultiArray: [e_x..e_rz (6), F_x..M_z (6)] pose error [m, rad] and force [N, Nm]."""
IMPEDANCE_STATUS_LAYOUT = (("e_x,e_y,e_z,e_rx,e_ry,e_rz,F_x,F_y,F_z,M_x,M_y,M_z", 12, 12),)
"""The one dimension (label, size, stride) of :data:`IMPEDANCE_STATUS`."""

#: All topics the hardware node publishes at 1 kHz (what a full recording holds at least).
HARDWARE_1KHZ_TOPICS = (
    JOINT_STATES,
    EXTERNAL_JOINT_TORQUES,
    EXTERNAL_WRENCH,
    CURRENT_POSE,
    DESIRED_JOINT_STATES,
    CLOCK,
    GT_EXTERNAL_JOINT_TORQUES,
    GT_APPLIED_WRENCH,
    GT_CONTACT_WRENCH,
    GT_FRICTION_TORQUES,
)


def is_hidden(name: str) -> bool:
    """A hidden topic, service or node name: one of its tokens starts with ``_`` (the ROS 2
    convention ``ros2 topic list`` and ``ros2 bag record -a`` follow, e.g. a CLI tool's own node)."""
    return any(part.startswith("_") for part in name.split("/") if part)
