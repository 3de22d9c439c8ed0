description: Paper I Exp. 4 - 15 s lead-through under tau = tau_ext with a simulated hand; Eq. 24 friction estimate std near zero velocity vs elsewhere, joint 3.
kind: stiction_friction_dispersion
sensing: panda_measured   # the thesis experiments run the imperfect robot (config/sensing/profiles.yaml)
scene:
  floor: false
plant: {}
params:
  q0: [0.0, -0.79, 0.0, -2.36, 0.0, 1.57, 0.79]
  duration: 15.0
  joint: 3
  bin_width: 0.01          # rad/s; the central bin is "near zero velocity"
  velocity_range: 0.2      # rad/s
  min_bin_samples: 100
  skip: 1.0                # s of fade-in not evaluated
  hand: {}                 # HandGuidanceSettings overrides (stiffness, amplitude, ...)
  operator: human          # pandahrc.operator.HumanOperator (or hand_guidance, the fallback)
  operator_profile: operator_1
  retarget_period: 1.5     # s, a new place to move the hand to
  amplitude: [0.08, 0.12, 0.06]   # m, per axis around the start
  grip_rotational_stiffness: 4.0  # Nm/rad, the gripping hand resisting twist
  grip_rotational_damping: 0.4    # Nms/rad
