# ros2 parameter file: pandahrc run hardware_node --ros-args --params-file config/hardware_node.yaml
hardware:
  ros__parameters:
    clock_mode: lockstep             # lockstep | realtime
    seed: 0
    torque_noise_std: 0.02           # Nm
    friction_model_scale: 0.9        # internal compensation / true friction
    observer_gain: 150.0             # 1/s
    observer_cutoff_hz: 100.0        # Hz
    torque_thresholds_upper: [35.0, 35.0, 32.0, 30.0, 29.0, 27.0, 24.0]
    force_thresholds_upper: [40.0, 40.0, 40.0, 35.0, 35.0, 35.0]
    publish_ground_truth: true
