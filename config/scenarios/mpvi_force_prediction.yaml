description: >
  Paper VI Sec. 6.4 (Figs. 9-10) as the paper describes it: "an operator was trying to move the
  robot away from its nominal trajectory ... the further away the robot was positioned ... the
  external force would be expected to increase linearly". A simulated operator
  (pandahrc.operator.HumanOperator, operator_1, seeded, hand at the TCP) grips at 5 s (past the
  Sec. 6.2 avoidance, which ends at ~4.9 s) and moves the TCP 0.2 m below the moving reference
  (0.2 m = 30 N / 150 N/m, Eq. 79's amplitude) by one minimum-jerk move, then holds it there to
  the end. The move is slow enough that the force is the impedance spring force: 3 s, where the
  robot's damping force D v_peak = D 1.875 d / T is ~10 % of K d (D = 2 sqrt(K); T >= 1.875 D /
  (0.1 K) = 3.06 s); operator_1's own 0.5-0.9 s repositioning moves make the force inertial and
  damping-dominated (mpvi_force_prediction_pull; `pandahrc bench mpvi-predictor` sweeps the move
  duration). Metrics as mpvi_force_prediction_pull: Eq. 78 MAE per lead j = 1..10 along z
  (Fig. 9) and as the norm, zero / constant / linear (Eq. 77 on the force) / jerk (Eq. 77 on the
  acceleration x the effective mass), means over the horizon, linear_beats_constant, rise time,
  min h. Paper (Fig. 9, no numbers printed): linear slightly better than constant; both clearly
  better than zero except at the last leads.
  The obstacle is a real ball of 2.5 cm radius (protect: the hand, finger and link 7 capsules keep off it, beyond
  Paper VI; pass = h >= 0 and no contact). Paper VI's form, the EE point and a virtual
  obstacle: --set protect.robot=tcp --set scene.objects.0.collide=false.
kind: mpvi_force_prediction
sensing: panda_measured   # the thesis experiments run the imperfect robot (config/sensing/profiles.yaml)
duration: 10.0             # t_max [s]: the reference ramp and the N = f t_max prediction times of Eq. 78
settle: 1.0                # h_p T_s: so every lead of every prediction time has its measured target
start: [0.358, -0.2, 0.395]
displacement: [0.1, 0.5, 0.1]
operator: {profile: operator_1, overrides: {move_duration: [3.0, 3.0]}}   # s, the quasi-static move (above)
pull:
  direction: [0.0, 0.0, -1.0]
  distance: 0.2            # m, hand intent away from the reference (30 N / 150 N/m)
  engage_time: 5.0         # s, decision (the hand acts one reaction delay later)
  return_time: null        # held to the end: the paper's operator moves the robot away
  release_time: null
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
