"""Message ↔ core conversions of the task planner: pure functions, no node state.

The JointState and TaskObjectArray parsers are hrc_motion's and the HumanArms one is
hrc_domain.ros's (one validated implementation each).
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Point
from hrc_domain.ros.conversions import human_arms_from_msg
from hrc_domain.types import Block, BlockState
from hrc_motion.ros.conversions import (
    arm_positions_from_joint_state,
    blocks_from_msg,
    is_robot_fault,
)

from hrc_interfaces.action import ExecuteTask
from hrc_interfaces.msg import StepRecord, TaskObjectArray
from hrc_interfaces.srv import ResetEpisode

from ..core.types import StepResult, TaskOutcome

# ExecuteTask results carry an infinite distance as this large finite value.
FINITE_INF = 1e9

__all__ = ["arm_positions_from_joint_state", "blocks_from_msg", "human_arms_from_msg",
           "remaining_from_msg", "reset_request",
           "blocks_from_reset", "goal_msg", "outcome_from_result", "step_record"]


def remaining_from_msg(msg: TaskObjectArray) -> tuple[Block, ...]:
    """Blocks still on the table, ascending id. Raises ValueError on a malformed message."""
    blocks = blocks_from_msg(msg)
    return tuple(blocks[i] for i in sorted(blocks) if blocks[i].state == BlockState.ON_TABLE)


def reset_request(seed: int, num_blocks: int, num_to_pick: int, human_model: str,
                  human_params: dict | None = None) -> ResetEpisode.Request:
    """The ResetEpisode request of an episode; unset parameters mean the sim's defaults."""
    params = dict(human_params or {})
    unknown = set(params) - {"sigma", "resample_period", "static_positions"}
    if unknown:
        raise ValueError(f"unknown human model parameters {sorted(unknown)}")
    return ResetEpisode.Request(
        seed=int(seed), num_blocks=int(num_blocks), num_to_pick=int(num_to_pick),
        human_model=str(human_model), sigma=float(params.get("sigma", 0.0)),
        resample_period=float(params.get("resample_period", 0.0)),
        static_positions=[float(v) for v in params.get("static_positions", [])])


def blocks_from_reset(response: ResetEpisode.Response) -> tuple[Block, ...]:
    """On-table blocks of a ResetEpisode response, ascending id."""
    return remaining_from_msg(TaskObjectArray(objects=list(response.tasks)))


def goal_msg(block: Block, block_size: float) -> ExecuteTask.Goal:
    """ExecuteTask goal for ``block``: its id and top-face centre (metres, base frame)."""
    top = np.asarray(block.position, dtype=float) + np.array([0.0, 0.0, block_size / 2])
    return ExecuteTask.Goal(task_id=int(block.id),
                            target=Point(x=float(top[0]), y=float(top[1]), z=float(top[2])))


def outcome_from_result(result: ExecuteTask.Result) -> TaskOutcome:
    """ExecuteTask result → TaskOutcome (a distance >= 1e9 reads as inf; a task aborted
    because the robot stopped answering is a ``fault``)."""
    achieved = bool(result.success)
    distance = float(result.min_distance)
    return TaskOutcome(
        achieved=achieved, goal_collision=bool(result.goal_collision) and not achieved,
        replans=int(result.replans),
        min_distance=math.inf if not math.isfinite(distance) or distance >= FINITE_INF
        else distance,
        contacts=int(result.contacts), duration=float(result.duration),
        message=str(result.message), fault=is_robot_fault(result))


def step_record(result: StepResult, action_xy, *, episode: int, step: int, seed: int,
                strategy: str, human_model: str, stamp) -> StepRecord:
    """One StepRecord (``/task_planner/steps``); an infinite min distance is sent as 1e9."""
    msg = StepRecord()
    msg.header.stamp = stamp
    msg.header.frame_id = "world"
    msg.episode, msg.step, msg.seed = int(episode), int(step), int(seed)
    msg.strategy, msg.human_model = str(strategy), str(human_model)
    msg.action_x, msg.action_y = float(action_xy[0]), float(action_xy[1])
    msg.task_id = int(result.task_id)
    msg.goal_collision, msg.achieved = bool(result.goal_collision), bool(result.achieved)
    msg.replans = int(result.replans)
    msg.reward = float(result.reward)
    msg.min_distance = (float(result.min_distance) if math.isfinite(result.min_distance)
                        else FINITE_INF)
    msg.contacts = int(result.contacts)
    return msg
