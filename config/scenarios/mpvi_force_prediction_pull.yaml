description: >
  Paper VI Sec. 6.4 (Figs. 9-10), a fast pull timed as Eq. 79 (the drift the paper describes is
  mpvi_force_prediction). A simulated operator (pandahrc.operator.HumanOperator,
  operator_1 as shipped, seeded, hand at the TCP) pulls the robot away from its nominal trajectory
  along -z while the MPVI controller (defaults, gamma = 5) follows the Sec. 6.2 reference ramp
  (Eq. 74) with its obstacle (the paper does not say which reference Sec. 6.4 used). The hand
  follows the reference and wants the TCP 0.2 m below it (0.2 m = 30 N / 150 N/m: the Eq. 79
  force, made "to resemble" Fig. 10, has 30 N amplitude; the arm's own stiffness, 300-500 N/m in
  series, leaves the robot 67-77 % of it at rest), then brings it back and lets go. Decision times
  6.0 / 6.75 / 7.5 s are the start / peak / end of Eq. 79's half sine (2.0 / 2.75 / 3.5 s) moved
  4 s later, past the Sec. 6.2 avoidance (MPVI corrects until ~5 s; Sec. 6.4 names no obstacle).
  Metrics: Eq. 78 MAE per lead j = 1..10 along z (Fig. 9) and as the norm for the zero,
  constant, linear (Eq. 77 on the force) and jerk (Eq. 77 as printed: least-squares slope of the
  Cartesian acceleration times the effective TCP mass) models, their means over the horizon,
  linear_beats_constant (mean over j), the force's 10-90 % rise time (Eq. 79: 0.49 s), min h.
  Paper (Fig. 9, no numbers printed): linear slightly better than constant; both clearly better
  than zero except at the last leads.
  The obstacle is a real ball of 2.5 cm radius (protect: the hand, finger and link 7 capsules keep off it, beyond
  Paper VI; pass = h >= 0 and no contact). Paper VI's form, the EE point and a virtual
  obstacle: --set protect.robot=tcp --set scene.objects.0.collide=false.
kind: mpvi_force_prediction
sensing: panda_measured   # the thesis experiments run the imperfect robot (config/sensing/profiles.yaml)
duration: 10.0             # t_max [s]: the reference ramp and the N = f t_max prediction times of Eq. 78
settle: 1.0                # h_p T_s: so every lead of every prediction time has its measured target
start: [0.358, -0.2, 0.395]
displacement: [0.1, 0.5, 0.1]
operator: {profile: operator_1, overrides: {}}   # overrides: profile ranges, e.g. move_duration: [a, b]
pull:
  direction: [0.0, 0.0, -1.0]
  distance: 0.2            # m, hand intent away from the reference (30 N / 150 N/m)
  engage_time: 6.0         # s, decisions (the hand acts one reaction delay later)
  return_time: 6.75        # null: hold until release
  release_time: 7.5
params:
  gamma: 5.0
  predictor: linear
plant: {}
protect:                   # what the barrier keeps apart: drives the scene object, the law and the metric
  robot: hand              # hand: link 7 + hand + finger capsules, R_i = r_i + r_o + clearance (beyond Paper VI); tcp: Paper VI's EE point
  tcp_radius: 0.025        # r_rb [m] of the EE sphere (robot: tcp: R = r_o + r_rb + clearance = 0.05 m, Paper VI's D_s)
  clearance: 0.0           # surface distance kept to the object [m]
  objects: [obstacle]
scene:
  floor: true
  objects:
    - {name: obstacle, type: sphere, size: [0.025], pos: [0.4, 0.0, 0.45], rgba: [0.85, 0.3, 0.25, 1], collide: true}
