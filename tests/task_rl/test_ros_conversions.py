"""Message <-> core conversions of the task planner, on hand-built messages."""

from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose
from hrc_domain.types import Block
from hrc_task_rl.core.types import StepResult
from hrc_task_rl.ros import conversions

from hrc_interfaces.action import ExecuteTask
from hrc_interfaces.msg import TaskObject, TaskObjectArray
from hrc_interfaces.srv import ResetEpisode


def task_object(block_id: int, x: float, y: float, state: int) -> TaskObject:
    pose = Pose()
    pose.position = Point(x=x, y=y, z=0.025)
    pose.orientation.w = 1.0
    return TaskObject(id=block_id, pose=pose, state=state)


def test_remaining_from_msg_keeps_on_table_blocks_sorted():
    msg = TaskObjectArray(objects=[task_object(7, 0.5, 0.1, TaskObject.STATE_ON_TABLE),
                                   task_object(2, 0.4, 0.0, TaskObject.STATE_IN_BIN),
                                   task_object(3, 0.6, -0.2, TaskObject.STATE_ON_TABLE),
                                   task_object(5, 0.6, -0.1, TaskObject.STATE_HELD)])
    blocks = conversions.remaining_from_msg(msg)
    assert [b.id for b in blocks] == [3, 7]
    np.testing.assert_allclose(blocks[0].position, (0.6, -0.2, 0.025))


def test_remaining_from_msg_rejects_nan_pose():
    msg = TaskObjectArray(objects=[task_object(1, math.nan, 0.0, TaskObject.STATE_ON_TABLE)])
    with pytest.raises(ValueError):
        conversions.remaining_from_msg(msg)


def test_reset_request_fields_and_defaults():
    request = conversions.reset_request(42, 12, 6, "gaussian", {"sigma": 0.05})
    assert (request.seed, request.num_blocks, request.num_to_pick) == (42, 12, 6)
    assert request.human_model == "gaussian" and request.sigma == 0.05
    assert request.resample_period == 0.0 and list(request.static_positions) == []
    static = conversions.reset_request(1, 4, 2, "static",
                                       {"static_positions": [0.5, 0.1, 0.6, -0.1]})
    assert list(static.static_positions) == [0.5, 0.1, 0.6, -0.1]
    with pytest.raises(ValueError, match="unknown human model parameters"):
        conversions.reset_request(1, 4, 2, "gaussian", {"speed": 1.0})


def test_blocks_from_reset_response():
    response = ResetEpisode.Response(success=True, message="", tasks=[
        task_object(1, 0.5, 0.0, TaskObject.STATE_ON_TABLE),
        task_object(0, 0.4, 0.1, TaskObject.STATE_ON_TABLE)])
    assert [b.id for b in conversions.blocks_from_reset(response)] == [0, 1]


def test_goal_msg_targets_block_top_face():
    goal = conversions.goal_msg(Block(4, (0.5, -0.1, 0.025)), block_size=0.05)
    assert goal.task_id == 4
    assert (goal.target.x, goal.target.y, goal.target.z) == pytest.approx((0.5, -0.1, 0.05))


def test_outcome_from_result():
    result = ExecuteTask.Result(success=False, goal_collision=True, replans=3, min_distance=1e9,
                                contacts=1, duration=2.5, message="goal occupied")
    outcome = conversions.outcome_from_result(result)
    assert not outcome.achieved and outcome.goal_collision and outcome.replans == 3
    assert math.isinf(outcome.min_distance) and outcome.contacts == 1
    done = conversions.outcome_from_result(ExecuteTask.Result(success=True, replans=1,
                                                              min_distance=0.2))
    assert done.achieved and not done.goal_collision and done.min_distance == 0.2


def test_step_record_carries_every_field():
    result = StepResult(task_id=5, goal_collision=False, achieved=True, replans=2,
                        min_distance=math.inf, contacts=0, distance=0.01, reward=0.79)
    msg = conversions.step_record(result, (0.45, -0.12), episode=3, step=4, seed=1003,
                                  strategy="ppo", human_model="gaussian",
                                  stamp=Time(sec=7))
    assert (msg.episode, msg.step, msg.seed, msg.task_id) == (3, 4, 1003, 5)
    assert msg.strategy == "ppo" and msg.human_model == "gaussian"
    assert (msg.action_x, msg.action_y) == (0.45, -0.12)
    assert msg.achieved and not msg.goal_collision and msg.replans == 2
    assert msg.reward == pytest.approx(0.79) and msg.min_distance == conversions.FINITE_INF
    assert msg.header.stamp.sec == 7
