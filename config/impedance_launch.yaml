# pandahrc launch config/impedance_launch.yaml [--processes]
nodes:
  - type: hardware_node
    params_file: config/hardware_node.yaml
  - type: cartesian_impedance_controller
    params_file: config/cartesian_impedance_controller.yaml
