description: >
  Paper VI Sec. 6.6. A simulated operator (pandahrc.operator.HumanOperator) holds the hand at
  the TCP and guides the peg toward a hole past a camera (D_s = 0.2 m) while the task reference
  ramps from start to end; MPVI keeps the hand out of the camera's safety sphere. Metrics: min h,
  external-force prediction MAE over the horizon (Eq. 78) for the zero, constant and linear models.
  The paper's final reference z = -0.55 m is below the robot base (table); 0.155 m is used.
  The camera is a real ball of 5 cm radius with Paper VI's 0.2 m safety sphere (r_o + r_rb + clearance);
  protect keeps the hand, finger and link 7 capsules 12.5 cm off its surface (beyond Paper VI; pass =
  h >= 0 and no contact). Paper VI's form: --set protect.robot=tcp.
kind: mpvi_assembly_camera
sensing: panda_measured   # the thesis experiments run the imperfect robot (config/sensing/profiles.yaml)
duration: 10.0
settle: 0.0
start: [0.3, -0.19, 0.683]
end: [0.087, 0.34, 0.155]
hole: [0.45, 0.25, 0.15]
operator: {profile: operator_1, engage_time: 0.5, release_time: 7.0, overrides: {}}   # overrides: profile ranges, e.g. move_duration: [a, b]
params:
  gamma: 5.0
  predictor: linear
plant: {}
protect:                   # what the barrier keeps apart: drives the scene object, the law and the metric
  robot: hand              # hand: link 7 + hand + finger capsules, R_i = r_i + r_o + clearance (beyond Paper VI); tcp: Paper VI's EE point
  tcp_radius: 0.025        # r_rb [m] of the EE sphere (robot: tcp: R = r_o + r_rb + clearance = 0.2 m, Paper VI's D_s)
  clearance: 0.125         # surface distance kept to the object [m]
  objects: [camera]
scene:
  floor: true
  objects:
    - {name: camera, type: sphere, size: [0.05], pos: [0.38, 0.0, 0.33], rgba: [0.15, 0.15, 0.18, 1], collide: true}
