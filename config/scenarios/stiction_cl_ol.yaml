description: Paper I Exp. 2 / Table 1 - final EE position error of MPC point-to-point runs, closed vs open loop, with and without null-space motion.
kind: stiction_cl_ol
sensing: panda_measured   # the thesis experiments run the imperfect robot (config/sensing/profiles.yaml)
scene:
  floor: false
plant: {}
params:
  runs: 5                # per start/goal pair and variant
  duration: 5.0          # T_F [s]
  settle: 0.5            # error measured this long after T_F [s]
  alpha: 0.3             # null-space amplitude [rad/s]; period = trajectory length
  nullspace_sampling: 0.001
  velocity_interpolation: linear   # node velocities linearly interpolated to 1 kHz (or foh)
  computation_delay: 0.02
  variants: [CL-NS, CL, OL-NS, OL]
  pairs:
    - [[0.0, -0.79, 0.0, -2.36, 0.0, 1.57, 0.79], [0.0, -0.35, 0.0, -1.85, 0.0, 1.50, 0.79]]
    - [[0.0, -0.79, 0.0, -2.36, 0.0, 1.57, 0.79], [0.6, -0.49, 0.0, -1.96, 0.0, 1.37, 1.09]]
    - [[0.3, -0.50, -0.3, -2.00, 0.2, 1.80, 0.50], [-0.4, -0.20, 0.2, -2.40, -0.2, 2.10, 1.20]]
    - [[-0.5, -0.90, 0.4, -2.60, -0.3, 1.90, 0.00], [0.2, -0.60, -0.2, -2.00, 0.3, 1.60, 0.60]]
