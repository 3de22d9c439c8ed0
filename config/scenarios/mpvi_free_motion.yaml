description: >
  Paper VI Sec. 6.2-6.3. Free-motion obstacle avoidance with MPVI and with the 1-step SCBF
  baseline (Paper IV, Eq. 47; its force realized as the compliance variation of Paper IV Eqs.
  48-51, and, reported as *_force, applied as computed), gamma in {1, 5, 10}; position MAE to the unperturbed impedance
  path (Eq. 75), its reduction at gamma = 5, min h (Eq. 25), time at risk, step times.
  The obstacle is a real ball of 2.5 cm radius (protect: the hand, finger and link 7 capsules keep off it, beyond
  Paper VI; pass = h >= 0 and no contact). Paper VI's form, the EE point and a virtual
  obstacle: --set protect.robot=tcp --set scene.objects.0.collide=false.
kind: mpvi_free_motion
sensing: panda_measured   # the thesis experiments run the imperfect robot (config/sensing/profiles.yaml)
duration: 10.0             # t_max [s]: the reference ramp (Eq. 74) and the MAE window
settle: 0.0
start: [0.358, -0.2, 0.395]
displacement: [0.1, 0.5, 0.1]
gammas: [1.0, 5.0, 10.0]
headline_gamma: 5.0
risk_margin: 0.01          # time at risk = time with h < risk_margin [m]
params:                    # MpviParameters (defaults = Paper VI Sec. 6.1)
  horizon: 10
  step: 0.1
  q_position: 1.0
  q_velocity: 1.0
  r_input: 0.1
  translational_stiffness: 150.0
  rotational_stiffness: 10.0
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
