"""HrcRosEnv: the task-planning env over the live ROS graph (speaks only ROS).

- reset: the ``/sim/reset_episode`` service (ResetEpisode);
- step: one ``/motion/execute_task`` action goal (ExecuteTask) per assigned task;
- hold (the wait after an occupied goal): one ``/motion/stand_by`` action goal (StandBy);
- observation: the task list and human arms topics — ground truth (``/sim/tasks``,
  ``/sim/human_arms``) or perception (``/perception/tasks``, ``/perception/human_arms``),
  by ``source``.

The env is handed a Node and never inits, spins or shuts the context down: the caller spins the
node in another thread (an executor), and the env's calls block the calling thread on events
that the node's callbacks set, each with a timeout and a message that says what is missing. The
task/reward core is :class:`~hrc_task_rl.core.env.HrcEnv`'s; only the collaborators differ:
:class:`~hrc_task_rl.ros.ros_world.RosTaskWorld` (reset, blocks, arms) and
:class:`~hrc_task_rl.ros.ros_executor.RosTaskExecutor` (tasks, holds, faults).
"""

from __future__ import annotations

from hrc_domain.scene import SceneConfig, load_cell
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node

from ..core.env import HrcEnv
from ..core.goal_check import make_goal_check
from ..core.observation import DEFAULT_HISTORY_TAU
from ..core.task import RewardWeights
from .ros_executor import RosTaskExecutor
from .ros_world import RosTaskWorld
from .waiting import ServerLost

__all__ = ["SOURCES", "HrcRosEnv", "RosTaskExecutor", "RosTaskWorld", "ServerLost"]

SOURCES = {
    "sim": ("/sim/tasks", "/sim/human_arms"),
    "perception": ("/perception/tasks", "/perception/human_arms"),
}


class HrcRosEnv(HrcEnv):
    """:class:`~hrc_task_rl.core.env.HrcEnv` (same spaces, rewards and episode end) over ROS.

    Args:
        node: an rclpy Node spun by the caller in another thread.
        source: ``"sim"`` (ground-truth topics) or ``"perception"``.
        tasks_topic, arms_topic: override the source's topics.
        reset_service, action_name: the sim's reset service and the motion server's action.
        num_blocks, human_model, human_params: the ResetEpisode request.
        timeout: wall seconds to wait for services, servers and first messages.
        task_timeout: wall seconds one pick-and-drop may take.
        goal_check, inflation: the goal check by name (``"motion"`` or ``"column"``) and its
            arm inflation, metres (keep it equal to the motion server's ``inflation``).
        num_to_pick, max_steps, arm_marking, weights (dict), occupied_hold, scene,
            observation, history_tau: as HrcEnv (the extra layers use only the task list and
            the arms topic, so they are the same over ``"perception"``).
        cell_file: the cell YAML (hrc_domain.scene.load_cell; "" = the default cell) when no
            ``scene`` is given; keep it the one sim_node and motion_server were given.
    """

    def __init__(self, node: Node, source: str = "sim", tasks_topic: str | None = None,
                 arms_topic: str | None = None, reset_service: str = "/sim/reset_episode",
                 action_name: str = "/motion/execute_task", num_blocks: int = 12,
                 human_model: str = "gaussian", human_params: dict | None = None,
                 num_to_pick: int = 6, max_steps: int = 20, arm_marking: str = "footprint",
                 weights: dict | None = None, occupied_hold: float = 1.0,
                 timeout: float = 30.0, task_timeout: float = 300.0,
                 goal_check: str = "motion", inflation: float = 0.02,
                 scene: SceneConfig | None = None, observation=(),
                 history_tau: float = DEFAULT_HISTORY_TAU, cell_file: str = "") -> None:
        if source not in SOURCES:
            raise ValueError(f"source must be one of {sorted(SOURCES)}, got {source!r}")
        scene = scene or load_cell(cell_file)
        group = ReentrantCallbackGroup()
        default_tasks, default_arms = SOURCES[source]
        world = RosTaskWorld(node, tasks_topic or default_tasks, arms_topic or default_arms,
                             reset_service, num_blocks, num_to_pick, human_model, human_params,
                             timeout, group)
        executor = RosTaskExecutor(node, world, action_name, scene.block_size, timeout,
                                   task_timeout, group)
        super().__init__(world, executor, make_goal_check(goal_check, scene, inflation),
                         scene=scene, num_to_pick=num_to_pick,
                         max_steps=max_steps, weights=RewardWeights(**(weights or {})),
                         arm_marking=arm_marking, occupied_hold=occupied_hold,
                         observation=observation, history_tau=history_tau)
        self.node = node
        self.human_model = human_model

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        observation, info = super().reset(seed=seed, options=options)
        # A sim restart before this reset belongs to the previous episode.
        self.executor.sim_restarted()  # (reads the newest clock)
        self.executor.restarts_at_episode_start = self.executor.sim_restarts
        return observation, info
