description: Paper I Exp. 3 - a closed-loop MPC plan that leaves joint 3 still, with and without null-space motion; time joint 3 spends static and EE path difference.
kind: stiction_static_joint
sensing: panda_measured   # the thesis experiments run the imperfect robot (config/sensing/profiles.yaml)
scene:
  floor: false
plant: {}
params:
  q0: [0.0, -0.79, 0.0, -2.36, 0.0, 1.57, 0.79]
  goal: [0.0, -0.35, 0.0, -1.85, 0.0, 1.50, 0.79]
  duration: 5.0
  alpha: 0.3
  joint: 3
  speed_threshold: 0.01   # rad/s (the plant's stiction band v_s)
