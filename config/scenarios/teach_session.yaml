# The main demo (`make demo`): a kinesthetic-teaching session that runs the whole suite in one
# composed lockstep run (see pandahrc/experiments/teach/session.py):
#   1. Paper I + impedance: the task trajectory (with the stiction-avoiding null-space oscillation)
#      runs the peg onto the box rim; Paper II labels the collision, the robot holds;
#   2. the person grabs the robot (labelled cooperation; teaching gains), drifts toward the camera
#      (Paper IV Cartesian SCBF stiffens the EE) and near the head (Paper V null-space SCBF moves
#      the elbow), aims by sight and inserts the peg, lets go;
#   3. Paper III: IRLC executes the recorded demonstration until the peg goes in on its own.
# Run: pandahrc scenario run teach_session --output out/teach_session
name: teach_session
description: kinesthetic teaching of a peg-in-hole with collision/cooperation labels, CBF camera/head, IRLC, bag, figures, video
kind: teach_session
sensing: ideal            # the demo chain; --sensing panda_measured for the imperfect robot
duration: 16.0            # s of the composed (taught) part; IRLC executions come on top
task: peg_in_hole         # config/tasks/<task>.yaml: box, peg, gains, IRLC gains (run with all 7 joints)
objects:                  # added to the task's scene; `obstacle: true` = a barrier of the safety filter
  - {name: camera, type: sphere, size: [0.05], pos: [0.60, 0.30, 0.22], rgba: [0.15, 0.15, 0.18, 1], obstacle: true}
  - {name: camera_stand, type: cylinder, size: [0.012, 0.085], pos: [0.60, 0.30, 0.085], rgba: [0.3, 0.3, 0.3, 1]}
  - {name: head, type: sphere, size: [0.10], pos: [0.06, 0.34, 0.70], rgba: [0.9, 0.75, 0.6, 0.7], obstacle: true}
impedance:                # cartesian_impedance_controller parameters on top of the task gains
  nullspace_stiffness: 10.0
  nullspace_pinv_damping: 0.0       # exact projector: the posture task (and Eq. 18) does not push the EE
  nullspace_motion_amplitude: 0.1   # Paper I Eq. 18 alpha [rad/s]
  nullspace_motion_period: 1.0      # T [s] (Paper I Exp. 1: 1 Hz)
safety_filter:            # cbf_safety_filter parameters (mode both: Paper IV then Paper V)
  protected_geometry: hand  # Cartesian rows for the hand, both fingers and the held peg (the task's tool)
  protection_clearance: 0.0
  safety_distance: 0.05
  braking_acceleration: 10.0
  gamma: 1.0
  exponent: 3
  activation_distance: 0.3
classifier:               # contact_classifier: as the contact scenarios (robust mode, tuned F_th)
  N: 500
  w_min: 10.0
  w_max: 100.0
  F_th: 0.08
  gamma: 6.2
  mode: robust
  cos_collision: 0.0
  tool_radius: 0.07       # the peg reaches 50 mm below the TCP
operator:                 # human_operator: holds the hand at the TCP
  profiles_file: operators/teach_session.yaml   # relative to config/
  profile: demonstrator
  body: panda_hand
  point_in_body: [0.0, 0.0, 0.1034]
teach:                    # the gains while the person guides (task file's teaching setting)
  stiffness: [5, 5, 5, 50, 50, 50]   # near zero; the safety filter needs K > 0 (K + dK, Paper IV Eqs. 48-51)
  damping: [10, 10, 10, 3, 3, 3]
script:                   # pandahrc.session.script.TeachScriptSettings (TCP positions, base frame [m])
  task:                   # a flawed task program: it lands the peg on the rim, 35 mm beside the hole
    - {t: 1.8, position: [0.455, 0.15, 0.30]}
    - {t: 2.8, position: [0.455, 0.15, 0.235]}
  grab_delay: 0.6
  guidance:
    - {position: [0.56, 0.27, 0.28], hold: 2.0}            # the drift toward the camera
    - {position: [0.42, 0.15, 0.27], hold: 1.5, aim: true} # above the hole, corrected by sight
    - {position: [0.42, 0.15, 0.225], hold: 2.0}           # down into the hole
  aim_tolerance: 0.001
  max_corrections: 3
  settle: 0.8
keep_session_data: false   # true: also write session_data.pkl (raw logs, to re-draw without re-running)
irlc:
  iterations: 3           # executions: iteration 0 = the demonstration as it is, then 2 IRLC updates
  stop_when_completed: false
video:
  enabled: true
  fps: 12.5
  size: [480, 640]          # height, width [px]
  camera: [1.5, 150.0, -22.0]   # distance [m], azimuth, elevation [deg]
  lookat: [0.4, 0.1, 0.3]
