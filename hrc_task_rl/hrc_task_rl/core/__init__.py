"""Plain-Python core of the task planner: observation grid, task/reward core, strategies, env.

No rclpy or hrc_interfaces imports here (the ROS adapters live in ``hrc_task_rl.ros``).
The in-process twin (``core.inproc``), training (``core.training``, ``core.callbacks``) and
rollouts (``core.rollout``) are imported from their modules.
"""

from .env import HrcEnv
from .goal_check import GripperColumnCheck, MotionGoalCheck, make_goal_check
from .grid import ActionMap, WorkspaceGrid
from .strategies import STRATEGY_NAMES, PlannerView, Strategy, make_strategy
from .task import PickTask, RewardWeights, nearest_block
from .types import Decision, GoalCheck, StepResult, TaskExecutor, TaskOutcome, TaskWorld

__all__ = [
    "ActionMap", "Decision", "GoalCheck", "GripperColumnCheck", "HrcEnv", "MotionGoalCheck",
    "PickTask", "PlannerView", "RewardWeights", "STRATEGY_NAMES", "StepResult", "Strategy",
    "TaskExecutor", "TaskOutcome", "TaskWorld", "WorkspaceGrid", "make_goal_check",
    "make_strategy", "nearest_block",
]
