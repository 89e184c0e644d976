"""PPO task planner, baselines and the Gym adapters over ROS and in-process.

Importing the package registers the gymnasium ids in :data:`ENV_IDS` (string entry points;
variants differ only in keyword arguments):

- ``HrcTask-v0``: in-process twin, gaussian human arms (the paper's training setting);
- ``HrcTaskUniform-v0``: in-process, uniform human arms (the robustness test);
- ``HrcTaskVerdict-v0``, ``HrcTaskVerdictHistory-v0``, ``HrcTaskRich-v0``: in-process,
  gaussian arms, the paper's grid plus extra layers (:data:`OBSERVATIONS`, documented in
  :mod:`hrc_task_rl.core.observation`);
- ``HrcTaskRos-v0``: :class:`~hrc_task_rl.ros.ros_env.HrcRosEnv`, needs ``node=`` (an rclpy
  Node spun by the caller).
"""

from gymnasium.envs.registration import register, registry

# Extra observation layers of each in-process id (empty: the paper's 3×10×10 grid).
OBSERVATIONS: dict[str, tuple[str, ...]] = {
    "HrcTask-v0": (),
    "HrcTaskUniform-v0": (),
    "HrcTaskVerdict-v0": ("verdict",),
    "HrcTaskVerdictHistory-v0": ("verdict", "history"),
    "HrcTaskRich-v0": ("verdict", "history", "steps_left"),
}
ENV_IDS: tuple[str, ...] = tuple(OBSERVATIONS)
ROS_ENV_IDS: tuple[str, ...] = ("HrcTaskRos-v0",)

_REGISTRATIONS = {
    env_id: ("hrc_task_rl.core.inproc:make_inproc_env",
             {"human_model": "uniform" if env_id == "HrcTaskUniform-v0" else "gaussian",
              **({"observation": layers} if layers else {})})
    for env_id, layers in OBSERVATIONS.items()
} | {
    "HrcTaskRos-v0": ("hrc_task_rl.ros.ros_env:HrcRosEnv", {}),
}

for _env_id, (_entry_point, _kwargs) in _REGISTRATIONS.items():
    if _env_id not in registry:
        register(id=_env_id, entry_point=_entry_point, kwargs=_kwargs)

__all__ = ["ENV_IDS", "OBSERVATIONS", "ROS_ENV_IDS"]
