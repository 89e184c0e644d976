"""Plain-Python core of hrc_sim (no rclpy): scene description, robot model, data types."""
