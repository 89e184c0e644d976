"""PPO task planner, baselines and the Gym adapters over ROS and in-process."""
