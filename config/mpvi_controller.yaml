# mpvi_controller (node name `mpvi_controller`): every parameter at its default, with its unit.
# ros2 run pandahrc mpvi_controller --ros-args --params-file config/mpvi_controller.yaml
# launch file: param: [{from: $(find-pkg-share pandahrc)/config/mpvi_controller.yaml}]
# ro = read-only (set at start-up only).
/**:
  ros__parameters:
    mode: mpvi                             # mpvi (Paper VI) or one_step (the Paper IV baseline)
    horizon: 10                            # h_p = h_c prediction steps (rebuilds the QP) [steps]
    step: 0.1                              # T_s prediction step [s]
    q_position: 1.0                        # Q weight on the position error [1/m^2]
    q_velocity: 1.0                        # Q weight on the velocity error [s^2/m^2]
    r_input: 0.1                           # R weight on the input deviation [1/N^2]
    gamma: 5.0                             # gamma of Eq. 28 [1/s]
    safety_distance: 0.05                  # D_s from the obstacle surface [m]
    obstacles: []                          # spheres [x, y, z, radius] * n, base frame [m]
    protected_geometry: tcp                # tcp (Paper VI's EE point, R = radius + safety_distance) | hand (hand and finger capsules, R_i = r_i + radius + protection_clearance; rebuilds the QP)
    protection_clearance: 0.0              # protected_geometry hand: surface distance kept to every obstacle [m] in [0, 1]
    predictor: linear                      # human-force model ['zero', 'constant', 'linear']
    slope_samples: 10                      # N_r of Eq. 77 [samples]
    slope_sample_period: 0.01              # spacing (block mean) of the N_r samples [s]
    linearization: reference               # barrier linearization ray ['reference', 'plan', 'current']
    max_correction: 0.0                    # bound per modal force-correction component [N]; 0 = none
    instant_constraint: true               # current-state barrier row (see pandahrc.mpvi.problem)
    instant_gain: 100.0                    # gamma_0 of the current-state row [1/s]
    instant_margin: 0.001                  # margin of the current-state row [m]
    model_tolerance: 0.001                 # relative change of W (max norm) that re-evaluates the LPV model [-]
    translational_stiffness: 150.0         # K_t [N/m]
    rotational_stiffness: 10.0             # K_r [Nm/rad]
    translational_damping: 0.0             # D_t [Ns/m]; 0 = 2 sqrt(K_t)
    rotational_damping: 0.0                # D_r [Nms/rad]; 0 = 2 sqrt(K_r)
    nullspace_stiffness: 0.5               # k_n [Nm/rad]
    delta_tau_max: 1.0                     # torque change limit per 1 ms cycle [Nm]
    baseline_braking_acceleration: 10.0    # a_br of Paper IV Eq. 31 [m/s^2]
    baseline_exponent: 1                   # Z of Paper IV kappa = gamma h^Z (odd) [-]
    baseline_realization: compliance       # 1-step force: compliance (Paper IV Eqs. 48-51, clipped to K' >= f K, dD >= 0) or force
    baseline_max_gain_factor: 10.0         # compliance realization: K' <= f K, D' <= f D [-]
    baseline_min_stiffness_fraction: 0.05  # compliance realization: K' >= f K [-]
    reference_velocity_feedforward: false  # damping on rho_d_dot - rho_dot (true) or on rho_dot as Paper VI Eq. 7 (false)
    solver: proxsuite                      # QP solver of Eq. 44: proxsuite (the default) or daqp (dual active set); a change builds a new QP (cold)
    transport: fast                  # 1 kHz message path: fast (fixed-layout CDR bytes) or ordinary (rclpy messages); same bytes on the wire; without this file PANDAHRC_TRANSPORT sets the default (ro)
