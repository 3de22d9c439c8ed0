# contact_classifier (node name `contact_classifier`): every parameter at its default, with its unit.
# ros2 run pandahrc contact_classifier --ros-args --params-file config/contact_classifier.yaml
# launch file: param: [{from: $(find-pkg-share pandahrc)/config/contact_classifier.yaml}]
# ro = read-only (set at start-up only).
/**:
  ros__parameters:
    N: 500                   # sliding-window length [samples] (Paper II: 500)
    w_min: 10.0              # lowest band frequency [Hz], >= 1/(N h)
    w_max: 100.0             # highest band frequency [Hz], <= 1/(2h)
    F_th: 0.85               # detection threshold on the band amplitude [N] (Eq. 4)
    gamma: 6.2               # Hadamard-quotient threshold (Eq. 6) [-]
    mode: paper              # classification: paper (Algorithm 2) or robust
    sample_period: 0.001     # h [s] (the robot's 1 ms)
    onset_lookback: 0.3      # backward search span [s]
    onset_tolerance: 0.1     # backward search noise tolerance [N]
    derivative_window: 0.01  # dF/dt forward difference [s]
    velocity_floor: 0.005    # EE speed counted as at rest [m/s]
    cos_collision: 0.5       # robust mode: collision iff -u_dF . u_v >= this [-]
    release_hold: 0.05       # robust mode: below F_th this long = stopped [s]
    merge_window: 0.02       # robust mode: onsets this close = same contact [s]
    tool_radius: 0.05        # robust mode: obstacle contacts lie this close to the TCP [m]
    moment_noise: 0.05       # robust mode: moment excess the tool test ignores [Nm]
    stop_window: 0.02        # robust mode: a collision stops the EE within this [s]
    stop_rate: 10.0          # robust mode: ... at deceleration/speed >= this [1/s]; 0 = off
    stop_difference: 0.005   # robust mode: velocity difference for the deceleration [s]
    rearm_settle: 0.2        # robust mode: re-arm tests start this long after a collision [s]
    energy_window: 0.1       # robust mode: external energy window [s]
    energy_threshold: 0.005  # robust mode: re-arm on external energy above this [J]; 0 = off
    moment_threshold: 0.3    # robust mode: re-arm on an off-tool moment change above this [Nm]; 0 = off
    rise_factor: 3.0         # robust mode: re-arm on F_w of an active axis rising this many times; 0 = off [-]
    rise_lag: 0.05           # robust mode: ... over this lag [s]
    poll_period: 0.0         # 0: a step as each input arrives (lockstep); > 0 (real time): inputs taken every this long [s], one wake per poll and bounded memory on a machine short of CPU (ro)
    transport: fast                  # 1 kHz message path: fast (fixed-layout CDR bytes) or ordinary (rclpy messages); same bytes on the wire; without this file PANDAHRC_TRANSPORT sets the default (ro)
