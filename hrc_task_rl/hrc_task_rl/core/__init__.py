"""Plain-Python core of the task planner: observation grid, task/reward core, strategies, env.

No rclpy or hrc_interfaces imports here (the ROS adapters live in ``hrc_task_rl.ros``).
"""
