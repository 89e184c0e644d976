"""PPO training against the live ROS graph (``train --backend ros``).

One HrcRosEnv on a node of this process, spun by an executor in a background thread; the sim
and the motion server must already be running on the same ROS_DOMAIN_ID (one graph is one
environment, so ``n_envs`` must be 1).
"""

from __future__ import annotations

import threading
from dataclasses import replace
from pathlib import Path

import rclpy
from hrc_motion.ros.executors import MultiThreadedExecutor

from ..core.training import TrainConfig, train
from .ros_env import HrcRosEnv


def train_over_ros(config: TrainConfig) -> Path:
    """Train PPO with HrcRosEnv; returns the saved model zip."""
    if config.n_envs != 1:
        raise ValueError("the ros backend drives one graph: use n_envs = 1")
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("hrc_train", context=context)
    executor = MultiThreadedExecutor(num_threads=4, context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, name="ros_spin", daemon=True)
    spinner.start()
    try:
        kwargs = {k: v for k, v in config.env_kwargs.items() if k != "node"}
        return train(replace(config, env_kwargs={}),
                     env_factory=lambda: HrcRosEnv(node, **kwargs))
    finally:
        executor.shutdown(timeout_sec=2.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        spinner.join(timeout=2.0)
