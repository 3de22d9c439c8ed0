# cbf_safety_filter (node name `cbf_safety_filter`): every parameter at its default, with its unit.
# ros2 run pandahrc cbf_safety_filter --ros-args --params-file config/cbf_safety_filter.yaml
# launch file: param: [{from: $(find-pkg-share pandahrc)/config/cbf_safety_filter.yaml}]
# ro = read-only (set at start-up only).
/**:
  ros__parameters:
    enabled: true                             # false: republish the nominal command unchanged
    mode: cartesian                           # cartesian (Paper IV) | nullspace (Paper V) | both
    dof: 6                                    # Cartesian filter: 6 (joint 7 locked, Paper IV) or 7 [-]
    gamma: 1.0                                # kappa(h) = gamma h^Z, gamma > 0 [unit of kappa / unit of h^Z]
    exponent: 3                               # Z of kappa, a positive odd integer [-]
    safety_distance: 0.05                     # D_s [m] (surface clearance; + obstacle/capsule radius)
    braking_acceleration: 10.0                # a_br [m/s^2] > 0
    protected_geometry: tcp                   # Cartesian filter: tcp (the paper's TCP point, D_s = safety_distance + r_o) or hand (hand and finger capsules, one row each, D_s,i = r_i + r_o + protection_clearance)
    protection_clearance: 0.0                 # protected_geometry hand: surface distance kept to every obstacle [m] in [0, 1]
    protected_tool: []                        # protected_geometry hand: a held tool as one more capsule, [ax, ay, az, bx, by, bz, radius] in the panda_hand frame [m]; empty = none
    stiffness: [250.0, 250.0, 250.0, 10.0, 10.0, 10.0]  # nominal K of the impedance controller (6) [N/m x3, Nm/rad x3]
    damping: []                               # nominal D (6); empty = 2 sqrt(K) [Ns/m x3, Nms/rad x3]
    nullspace_stiffness: 10.0                 # nominal k_n of Eq. 15 [Nm/rad]
    nullspace_damping: -1.0                   # nominal d_n [Nm s/rad]; < 0 = 2 sqrt(k_n)
    nullspace_ramp: []                        # the nominal's k_n ramps in (raised cosine) from t0 over T: [t0, T] [s of sim time]; empty = none
    beta: 1.0                                 # W_z = diag(1, beta) (Paper V Eq. 28) [-]
    activation_distance: 0.3                  # null space: links farther than this add no row [m]
    q_desired: []                             # q_D (7) [rad]; empty = Eq. 16 for the current EE pose
    tank_initial_energy: 2.0                  # T(0) [J]
    tank_floor: 0.1                           # delta [J] > 0
    tank_ceiling: 4.0                         # T_bar [J]
    fallback_joint_damping: [40.0, 40.0, 40.0, 40.0, 10.0, 10.0, 5.0]  # Cartesian fallback tau = C dq - D_j dq [Nm s/rad] (7)
    fallback_nullspace_damping: 20.0          # null-space fallback d_n' [Nm s/rad]
    sphere_obstacles: []                      # [x, y, z, r] per sphere [m]
    capsule_obstacles: []                     # [ax, ay, az, bx, by, bz, r] per capsule [m]
    obstacle_names: ['']                      # names of the parameter obstacles (spheres first); [''] = auto
    solver: proxsuite                         # QP solver of both filters: proxsuite (the default) | daqp (dual active set) | closed_form (mode nullspace only: Eq. 45's two-variable QP solved exactly); a change rebuilds the filters, as every parameter change does
    marker_rate: 10.0                         # ~/markers rate (obstacle shells of radius r + safety_distance) [Hz of simulated time] (0: off) (ro)
    impedance_status_topic: /cartesian_impedance_controller/status  # status [e (6), F (6)] of the nominal impedance controller (pose error for Eqs. 48-51) (ro)
    poll_state: true                          # true: joint states and external torques taken when a nominal arrives (one wake per cycle); false: a callback per message (ro)
    transport: fast                  # 1 kHz message path: fast (fixed-layout CDR bytes) or ordinary (rclpy messages); same bytes on the wire; without this file PANDAHRC_TRANSPORT sets the default (ro)
