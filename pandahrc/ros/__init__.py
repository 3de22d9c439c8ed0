"""ROS conventions: DDS environment, topic names, message conversion, parameter helpers."""
