"""rclpy nodes: thin shells that translate messages and parameters to and from the cores."""
