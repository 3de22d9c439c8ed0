description: Hold a pose under Cartesian impedance, push the hand with 15 N for 1 s, release.
kind: chain
sensing: ideal            # foundation check of the ideal plant (config/sensing/profiles.yaml)
duration: 5.0
scene:
  floor: true
hardware:
  q0: [0.0, -0.7853981633974483, 0.0, -2.356194490192345, 0.0, 1.5707963267948966, 0.7853981633974483]
nodes:
  - type: cartesian_impedance_controller
    parameters:
      translational_stiffness: 200.0
      rotational_stiffness: 10.0
      nullspace_stiffness: 0.5
script:
  - {t: 1.0, duration: 1.0, body: panda_hand, force: [15.0, 0.0, 0.0]}
metrics: impedance_push
params:
  settle_time: 2.0
  skip: 0.2
