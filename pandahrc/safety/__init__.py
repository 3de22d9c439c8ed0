"""Safety filters of Papers IV and V: SCBF-based compliance variation with energy tanks.

Core only (numpy, pinocchio, proxsuite; no rclpy). The ROS shell is
:mod:`pandahrc.nodes.cbf_safety_filter`; the experiments are in
:mod:`pandahrc.experiments.safety`.
"""
