name: cbf_head_nullspace
description: >
  Paper V Sec. 5: 7-DOF assembly-like EE motion with null-space posture control toward mid-range while an
  operator's head (moving sphere) comes near the elbow; the null-space SCBF filter varies k_n, d_n.
  Runs on the nodes (impedance controller with nullspace_target mid_range, cbf_safety_filter mode
  nullspace, the head's pose on ~/obstacle_poses/head) or --via direct on the same stages.
kind: cbf_head_nullspace
sensing: panda_measured   # the thesis experiments run the imperfect robot (config/sensing/profiles.yaml)
duration: 5.0
params:
  filter_enabled: true
  compare_baseline: true            # also filter off (ee_deviation, baseline_*) and no null-space motion
  stiffness: [2000, 2000, 2000, 80, 80, 80]   # Cartesian K [N/m, Nm/rad], D = 2 sqrt(K): a stiff assembly task (EE deviation ~ 1/K)
  nullspace_stiffness: 10.0         # k_n [Nm/rad]
  nullspace_damping: 6.3            # d_n [Nm s/rad]
  beta: 1.0                         # W_z = diag(1, beta) (Eq. 28)
  gamma: 1.0
  exponent: 3
  safety_distance: 0.05             # clearance added to capsule + head radius [m]
  braking_acceleration: 10.0
  activation_distance: 0.3
  tank: {initial_energy: 2.0, floor: 0.1, ceiling: 4.0, alpha_fraction: 0.5, coriolis_bound: 1.0}
  start: {q_reference: [0.0, -0.5, 0.0, -2.2, 0.0, 1.75, 0.785], swivel: 1.2}
  trajectory: {start: 1.0, duration: 3.0, offset: [0.0, -0.15, -0.10]}
  nullspace_start: {at: 1.0, ramp: 0.5}   # the posture task ramps in with the assembly step (both nodes' nullspace_ramp)
  head: {radius: 0.10, start: [-0.07, 0.50, 0.80], near: [-0.07, 0.28, 0.66], approach_at: 0.1, approach_duration: 0.8,
         retreat_at: 3.0, retreat_duration: 1.0}
plant: {}
scene:
  floor: true
  objects:
    - {name: head, type: sphere, size: [0.10], pos: [-0.07, 0.55, 0.80], rgba: [0.9, 0.75, 0.6, 0.6], collide: true, movable: true}   # contacts: the metric
