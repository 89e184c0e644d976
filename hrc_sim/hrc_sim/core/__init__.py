"""Plain-Python core of hrc_sim (no rclpy): the PyBullet World, human motion, rendering."""
