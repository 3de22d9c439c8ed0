# cartesian_impedance_controller (node name `cartesian_impedance_controller`): every parameter at its default, with its unit.
# ros2 run pandahrc cartesian_impedance_controller --ros-args --params-file config/cartesian_impedance_controller.yaml
# launch file: param: [{from: $(find-pkg-share pandahrc)/config/cartesian_impedance_controller.yaml}]
# ro = read-only (set at start-up only).
/**:
  ros__parameters:
    translational_stiffness: 200.0   # K_t [N/m] (franka range 0-400; here 0-5000)
    rotational_stiffness: 10.0       # K_r [Nm/rad]
    stiffness: []                    # full diagonal K (6) [N/m x3, Nm/rad x3]; overrides the two above
    damping: []                      # diagonal D (6) [Ns/m x3, Nms/rad x3]; empty = 2 sqrt(K)
    nullspace_stiffness: 0.5         # k_n [Nm/rad]
    q_nullspace: []                  # null-space posture (7) [rad]; empty = q at start
    delta_tau_max: 1.0               # torque change limit per 1 ms cycle [Nm]
    stats_file: ''                   # on shutdown, write per-step compute-time statistics (JSON) here (ro)
    nullspace_pinv_damping: 0.2      # lambda of the damped J^T pseudo-inverse in the null-space projector (franka: 0.2; 0 = exact, no posture torque leaks into the task) [-]
    nullspace_motion_amplitude: 0.0  # Paper I Eq. 18 alpha [rad/s]: null-space oscillation against joint stiction; 0 = off
    nullspace_motion_period: 1.0     # Paper I Eq. 18 T [s] (Exp. 1: 1 s)
    nullspace_target: posture        # posture (franka: q_nullspace, or q at start) | mid_range (Paper V Eq. 15 toward q_D of Eq. 16 for the target pose, task force decoupled: the null-space safety filter's nominal)
    nullspace_damping: -1.0          # d_n [Nm s/rad]; < 0 = 2 sqrt(k_n)
    nullspace_ramp: []               # mid_range: k_n ramps in (raised cosine) from t0 over T: [t0, T] [s of sim time]; empty = none
    equilibrium_filter: 0.005        # per-cycle smoothing of equilibrium jumps (1 = none) [-]
    transport: fast                  # 1 kHz message path: fast (fixed-layout CDR bytes) or ordinary (rclpy messages); same bytes on the wire; without this file PANDAHRC_TRANSPORT sets the default (ro)
