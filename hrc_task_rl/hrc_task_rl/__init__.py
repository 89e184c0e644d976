"""PPO task planner, baselines and the Gym adapters over ROS and in-process.

Importing the package registers the gymnasium ids in :data:`ENV_IDS` (string entry points;
variants differ only in keyword arguments):

- ``HrcTask-v0``: in-process twin, gaussian human arms (the paper's training setting);
- ``HrcTaskUniform-v0``: in-process, uniform human arms (the robustness test);
- ``HrcTaskRos-v0``: :class:`~hrc_task_rl.ros.ros_env.HrcRosEnv`, needs ``node=`` (an rclpy
  Node spun by the caller).
"""

from gymnasium.envs.registration import register, registry

ENV_IDS: tuple[str, ...] = ("HrcTask-v0", "HrcTaskUniform-v0")
ROS_ENV_IDS: tuple[str, ...] = ("HrcTaskRos-v0",)

_REGISTRATIONS = {
    "HrcTask-v0": ("hrc_task_rl.core.inproc:make_inproc_env", {"human_model": "gaussian"}),
    "HrcTaskUniform-v0": ("hrc_task_rl.core.inproc:make_inproc_env", {"human_model": "uniform"}),
    "HrcTaskRos-v0": ("hrc_task_rl.ros.ros_env:HrcRosEnv", {}),
}

for _env_id, (_entry_point, _kwargs) in _REGISTRATIONS.items():
    if _env_id not in registry:
        register(id=_env_id, entry_point=_entry_point, kwargs=_kwargs)

__all__ = ["ENV_IDS", "ROS_ENV_IDS"]
