name: cbf_egg_guidance
description: >
  Paper IV Sec. 4: kinesthetic teaching past a fragile object (an egg); a simulated operator pulls the
  hand toward it while the Cartesian SCBF filter varies the compliance (6-DOF, joint 7 locked).
  The barriers keep the hand and both fingers off the egg (beyond the paper, which protects the TCP
  point only; protect.robot: tcp is the paper's form). Runs on the nodes (impedance controller on the
  path, cbf_safety_filter on its command, the person as an input node) or --via direct on the same stages.
kind: cbf_egg_guidance
sensing: panda_measured   # the thesis experiments run the imperfect robot (config/sensing/profiles.yaml)
duration: 6.0
params:
  filter_enabled: true
  compare_baseline: true          # also run with the filter off: baseline_* metrics
  dof: 6                          # joint 7 locked (Paper IV); 7 = full robot
  stiffness: [250, 250, 250, 10, 10, 10]   # K [N/m, Nm/rad]; D = 2 sqrt(K)
  gamma: 1.0
  exponent: 3
  braking_acceleration: 10.0      # a_br [m/s^2]
  tank: {initial_energy: 2.0, floor: 0.1, ceiling: 4.0, alpha_fraction: 0.5, coriolis_bound: 1.0}
  trajectory: {start: 0.5, duration: 4.0, offset: [0.0, 0.25, 0.0]}
  operator: {profile: operator_1, body: panda_hand, engage_at: 1.2, release_at: 4.2}
protect:                          # what the barriers keep apart: drives the filter and the metric
  robot: hand                     # hand: hand + finger capsules (URDF = MuJoCo); tcp: the paper's TCP sphere
  tcp_radius: 0.025               # r_rb [m] of the TCP sphere (robot: tcp; D_s = r_rb + r_o = 0.05 m, Eq. 25)
  clearance: 0.0                  # surface distance kept to the object [m]
  objects: [egg]                  # scene objects protected, with their own shape and size
plant:
  q0: [0.0, -0.7854, 0.0, -2.3562, 0.0, 1.5708, -1.5708]
scene:
  floor: true
  hold_joints: {7: -1.5708}
  objects:
    - {name: egg, type: sphere, size: [0.025], pos: [0.307, 0.125, 0.37], rgba: [0.95, 0.9, 0.75, 1], collide: true}
