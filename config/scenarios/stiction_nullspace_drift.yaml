description: Paper I Exp. 1 - pure null-space motion (alpha 3, 1 Hz, 10 s, open loop); EE drift per null-space sampling period 1/2/5/10 ms.
kind: stiction_nullspace_drift
sensing: panda_measured   # the thesis experiments run the imperfect robot (config/sensing/profiles.yaml)
# panda_link1's collision capsule intersects the foundation's floor plane: run without the floor
scene:
  floor: false
plant: {}
params:
  q0: [0.0, -0.79, 0.0, -2.36, 0.0, 1.57, 0.0]   # Eq. 22
  alpha: 3.0             # rad/s (Eq. 18)
  frequency: 1.0         # Hz
  duration: 10.0         # s
  settle: 0.2            # s after the motion before measuring
  samplings: [0.001, 0.002, 0.005, 0.01]   # s
  velocity_limit_scale: 0.9   # |dq_ref| <= 0.9 dq_max: alpha=3 needs 2.16 rad/s on joint 1 (limit 2.175); the
                              # velocity loop overshoots the held peaks by ~0.04 dq_max
