# The person of the teaching session (config/scenarios/teach_session.yaml): an experienced
# demonstrator as in the task files' `demonstration.operator` (compliant, precise, no aiming
# error of its own: the session's script aims by sight, and on a re-targeted move
# pandahrc.operator.HumanOperator would apply a profile's direction error and overshoot to the
# whole displacement since the grip onset, not to the corrective sub-move).
profiles:
  - name: demonstrator
    experience: experienced
    description: teaches the robot a task; smooth, precise, corrects by sight
    arm_stiffness: [1000, 1400]
    arm_damping: [45, 60]
    move_duration: [0.9, 1.2]
    overshoot: [0.0, 0.0]
    onset_time: [0.15, 0.30]
    release_time: [0.20, 0.40]
    reaction_delay: [0.15, 0.30]
    tracking_lag: [0.0, 0.02]
    grasp_impulse: [0.01, 0.02]
    tremor_rms: [3.0e-5, 8.0e-5]
    tremor_band: [8, 12]
    direction_error: [0, 0]
    force_max: 30
