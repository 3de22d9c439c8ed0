"""pandahrc: franka_ros-style pHRC controller nodes on a MuJoCo-simulated Panda.

Subpackages (one concern each):

- :mod:`pandahrc.model`     the Panda description (one URDF feeds MuJoCo and pinocchio), limits, dynamics
- :mod:`pandahrc.plant`     the simulated robot: MuJoCo scene, friction, momentum observer, reflexes
- :mod:`pandahrc.control`   control laws as pure ``compute(inputs) -> outputs`` classes (no rclpy)
- :mod:`pandahrc.ros`       ROS conventions: DDS environment, topic names, message conversion, parameters
- :mod:`pandahrc.nodes`     rclpy nodes that translate messages to and from the cores
- :mod:`pandahrc.scenarios` scenario YAML loading, the lockstep/realtime runner and per-scenario metrics
- :mod:`pandahrc.bench`     benchmarks that print and write JSON
- :mod:`pandahrc.cli`       the ``pandahrc`` command line (ros2-verb equivalents)
"""

from pandahrc.reproducible_blas import pin_openblas_kernels

pin_openblas_kernels()  # before anything below imports numpy

__version__ = "0.1.0"
