"""Plain-Python core of hrc_perception (no rclpy, no hrc_interfaces)."""
