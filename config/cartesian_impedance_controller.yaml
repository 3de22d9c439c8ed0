# ros2 parameter file: pandahrc run cartesian_impedance_controller --ros-args --params-file config/cartesian_impedance_controller.yaml
cartesian_impedance_controller:
  ros__parameters:
    translational_stiffness: 200.0   # N/m
    rotational_stiffness: 10.0       # Nm/rad
    nullspace_stiffness: 0.5         # Nm/rad
    delta_tau_max: 1.0               # Nm per 1 ms cycle (1000 Nm/s)
    equilibrium_filter: 0.005        # franka's per-cycle target smoothing
