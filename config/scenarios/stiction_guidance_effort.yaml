description: The point of Paper I - force an operator needs to start a path correction during the Exp. 3 trajectory, with vs without null-space motion, seeded repetitions.
kind: stiction_guidance_effort
sensing: panda_measured   # the thesis experiments run the imperfect robot (config/sensing/profiles.yaml)
scene:
  floor: false
plant: {}
params:
  q0: [0.0, -0.79, 0.0, -2.36, 0.0, 1.57, 0.79]
  goal: [0.0, -0.35, 0.0, -1.85, 0.0, 1.50, 0.79]
  duration: 4.0            # T_F [s]
  alpha: 0.3
  repetitions: 20
  push_time: 1.0           # s (near T_F/4: null-space speed at its peak)
  push_jitter: 0.1         # s, seeded
  start_distance: 0.001    # m along the push direction = "the motion started"
  push: {}                 # CorrectionPushSettings overrides (direction, distance, force_rate, hold, ...)
