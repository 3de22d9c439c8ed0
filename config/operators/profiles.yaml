# Simulated operator populations for pandahrc.operator (see pandahrc/operator/profile.py).
# Every trait is a uniform range [lo, hi] drawn once per engagement (seeded).
# Four profiles as Paper II's four operators, from experienced to inexperienced: stiffer arms
# (co-contraction), shorter and overshooting moves (less smooth), faster grip onset, more tremor,
# longer reaction, later tracking of the moving robot, harder grasps and larger direction errors
# with less experience.
profiles:
  - name: operator_1
    experience: experienced
    description: expert user of the robot; slow, smooth, compliant guidance
    arm_stiffness: [300, 500]
    arm_damping: [15, 25]
    move_duration: [0.5, 0.9]
    overshoot: [0.0, 0.05]
    onset_time: [0.15, 0.30]
    release_time: [0.20, 0.40]
    reaction_delay: [0.15, 0.25]
    tracking_lag: [0.0, 0.03]
    grasp_impulse: [0.02, 0.05]
    tremor_rms: [2.0e-5, 6.0e-5]
    tremor_band: [8, 12]
    direction_error: [0, 5]
    force_max: 30
  - name: operator_2
    experience: experienced
    description: regular user; a little quicker and less precise
    arm_stiffness: [400, 700]
    arm_damping: [18, 30]
    move_duration: [0.4, 0.7]
    overshoot: [0.0, 0.10]
    onset_time: [0.10, 0.25]
    release_time: [0.15, 0.35]
    reaction_delay: [0.15, 0.30]
    tracking_lag: [0.01, 0.04]
    grasp_impulse: [0.03, 0.07]
    tremor_rms: [4.0e-5, 1.0e-4]
    tremor_band: [8, 12]
    direction_error: [0, 10]
    force_max: 30
  - name: operator_3
    experience: inexperienced
    description: first sessions with the robot; stiffer arm, quick grabs, overshooting moves
    arm_stiffness: [500, 900]
    arm_damping: [20, 35]
    move_duration: [0.3, 0.6]
    overshoot: [0.05, 0.25]
    onset_time: [0.05, 0.15]
    release_time: [0.10, 0.25]
    reaction_delay: [0.20, 0.35]
    tracking_lag: [0.02, 0.06]
    grasp_impulse: [0.05, 0.10]
    tremor_rms: [8.0e-5, 2.0e-4]
    tremor_band: [8, 12]
    direction_error: [0, 15]
    force_max: 35
  - name: operator_4
    experience: inexperienced
    description: hesitant novice; stiff, jerky, abrupt grabs and releases, enhanced tremor
    arm_stiffness: [700, 1200]
    arm_damping: [25, 40]
    move_duration: [0.25, 0.5]
    overshoot: [0.15, 0.35]
    onset_time: [0.03, 0.10]
    release_time: [0.05, 0.20]
    reaction_delay: [0.25, 0.40]
    tracking_lag: [0.03, 0.08]
    grasp_impulse: [0.06, 0.14]
    tremor_rms: [1.5e-4, 3.5e-4]
    tremor_band: [8, 12]
    direction_error: [0, 20]
    force_max: 35
