# hardware_node (node name `hardware`): every parameter at its default, with its unit.
# ros2 run pandahrc hardware_node --ros-args --params-file config/hardware_node.yaml
# launch file: param: [{from: $(find-pkg-share pandahrc)/config/hardware_node.yaml}]
# ro = read-only (set at start-up only).
/**:
  ros__parameters:
    clock_mode: lockstep                      # lockstep (simulated time) or realtime (wall clock 1 kHz) (ro)
    seed: 0                                   # seed of every random draw of the plant (noise, stiction) [-] (ro)
    q0: [0.0, -0.7853981633974483, 0.0, -2.356194490192345, 0.0, 1.5707963267948966, 0.7853981633974483]  # initial joint angles [rad] (ro)
    scene: ''                                 # scene YAML text or path (objects, payload, hold_joints) (ro)
    torque_noise_std: 0.02                    # torque sensor noise std [Nm] (ro)
    sensing: ideal                            # sensing profile of config/sensing/profiles.yaml (ideal: no sensing errors beyond the noise above) (ro)
    friction_model_scale: 0.9                 # internal friction compensation / true friction [-] (ro)
    observer_gain: 150.0                      # momentum observer gain K_O [1/s] (ro)
    observer_cutoff_hz: 100.0                 # tau_ext_hat_filtered low-pass cutoff [Hz] (>=1000: off) (ro)
    torque_thresholds_upper: [35.0, 35.0, 32.0, 30.0, 29.0, 27.0, 24.0]  # external joint torque above which joint_reflex triggers [Nm]
    force_thresholds_upper: [40.0, 40.0, 40.0, 35.0, 35.0, 35.0]  # external EE wrench above which cartesian_reflex triggers [N, Nm]
    wait_for_applied_wrench: false            # lockstep: also wait for an applied wrench answering each state (ro)
    publish_ground_truth: true                # publish /ground_truth/* (evaluation only)
    resend_timeout: 0.05                      # lockstep: republish the state after this wall time [s]
    autostart: true                           # publish the first state at start-up (false: wait for start()) (ro)
    max_sim_time: 0.0                         # stop stepping once simulated time reaches this [s] (0: never) (ro)
    speed_factor: 1.0                         # realtime: simulated time per wall time [-] (0.1-10; lockstep: refused)
    start_paused: false                       # realtime: start paused (no step, no state published) until /hardware/pause with data: false, so every node can join first (lockstep: refused) (ro)
    step_count: 1                             # realtime, paused: cycles one /hardware/step call advances [-]
    viewer: false                             # open MuJoCo's passive viewer on the simulation (mouse pushes the robot; needs a display) (ro)
    safety_status_topic: /cbf_safety_filter/status  # safety filter status (diagnostic_msgs/DiagnosticStatus, key h_min) shown in the viewer (ro)
    stats_file: ''                            # on shutdown, write per-step compute-time statistics (JSON) here (ro)
    spin_margin: 0.0                          # realtime: wait for callbacks until this long before each tick, then poll without sleeping [s] (0: only wait, the choice under SCHED_FIFO and where more busy processes than cores share the machine; 0.001: always poll, refused under SCHED_FIFO on one CPU) (ro)
    status_rate: 100.0                        # status topic rate [Hz] (plus on every mode change)
    marker_rate: 30.0                         # ~/markers rate (scene, force arrows, contact colour) [Hz of simulated time] (0: off) (ro)
    contact_state_topic: /contact_classifier/state  # classifier state (std_msgs/UInt8) that colours the contact marker (ro)
    transport: fast                  # 1 kHz message path: fast (fixed-layout CDR bytes) or ordinary (rclpy messages); same bytes on the wire; without this file PANDAHRC_TRANSPORT sets the default (ro)
