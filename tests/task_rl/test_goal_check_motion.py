"""MotionGoalCheck: the pick-and-drop's goal configurations against hrc_motion's model."""

from __future__ import annotations

import numpy as np
from hrc_domain.types import Block, Capsule, CapsuleKind, HumanArmsState, Side
from hrc_task_rl.core.goal_check import MotionGoalCheck


def arm_at(x: float, y: float) -> HumanArmsState:
    """A left forearm along +x ending in a hand at (x, y), at the paper's fixed height."""
    return HumanArmsState(0.0, (
        Capsule(Side.LEFT, CapsuleKind.CYLINDER, (x + 0.36, y, 0.1), (x + 0.08, y, 0.1), 0.045),
        Capsule(Side.LEFT, CapsuleKind.SPHERE, (x, y, 0.1), (x, y, 0.1), 0.06)))


def test_block_under_an_arm_is_occupied_and_a_far_one_is_free():
    check = MotionGoalCheck()
    block = Block(3, (0.50, -0.20, 0.025), yaw=0.0)
    assert check(block, arm_at(0.50, -0.20))
    assert not check(block, arm_at(0.50, 0.30))
    assert not check(block, HumanArmsState(0.0, ()))


def test_goal_configurations_are_cached_and_match_the_collision_model():
    check = MotionGoalCheck()
    block = Block(1, (0.45, 0.10, 0.025), yaw=0.4)
    goals = check.goal_configurations(block)
    assert goals.shape == (2, 7) and check.goal_configurations(block) is goals
    arms = arm_at(0.47, 0.12)
    check.model.set_human_arms(arms)
    expected = any(check.model.in_collision(q) for q in goals)
    assert check(block, arms) == expected
    # A moved block is a new pose: new goals.
    moved = Block(1, (0.46, 0.10, 0.025), yaw=0.4)
    assert not np.array_equal(check.goal_configurations(moved), goals)
