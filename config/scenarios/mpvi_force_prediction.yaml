description: >
  Paper VI Sec. 6.4 (Figs. 9-10). A simulated operator (pandahrc.operator.HumanOperator,
  operator_1, hand at the TCP) pulls the robot away from its nominal trajectory along -z while
  the MPVI controller (defaults, gamma = 5) follows the Sec. 6.2 reference ramp (Eq. 74, the
  paper does not say which reference Sec. 6.4 used; Sec. 6.2's is the free-motion one) with its
  obstacle. The hand follows the reference and holds the TCP 0.2 m below it (0.2 m = 30 N / 150
  N/m: the Eq. 79 force, "made to resemble" Fig. 10, is 30 N; through the arm's own compliance the
  robot gets ~70 % of it), then brings it back and lets go: decisions at 2.0 / 2.75 / 3.5 s, the
  start / peak / end of Eq. 79's half sine. Metrics: Eq. 78 MAE per lead j = 1..10 along z and as
  the norm for zero, constant, linear (Eq. 77 on the force) and jerk (Eq. 77 as printed: slope of
  the Cartesian acceleration times the effective TCP mass) predictions, their means over the
  horizon, linear_beats_constant, min h. Paper (Fig. 9, no numbers printed): linear slightly
  better than constant; both clearly better than zero except at the last leads.
kind: pandahrc.mpvi.scenarios:force_prediction
duration: 10.0             # t_max [s]: the reference ramp and the N = f t_max prediction times of Eq. 78
settle: 1.0                # h_p T_s: so every lead of every prediction time has its measured target
start: [0.358, -0.2, 0.395]
displacement: [0.1, 0.5, 0.1]
obstacles:
  - {name: obstacle, center: [0.4, 0.0, 0.45], radius: 0.0}
operator: {profile: operator_1, overrides: {}}   # overrides: profile ranges, e.g. move_duration: [a, b]
pull:
  direction: [0.0, 0.0, -1.0]
  distance: 0.2            # m, hand intent away from the reference (30 N / 150 N/m)
  engage_time: 6.0         # s, decisions (the hand acts one reaction delay later)
  return_time: 6.75        # null: hold until release
  release_time: 7.5
params:
  safety_distance: 0.05
  gamma: 5.0
  predictor: linear
plant: {}
scene:
  floor: true
