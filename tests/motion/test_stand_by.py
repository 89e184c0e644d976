"""The executor's stand-by: the one hold primitive for standing still outside a move (the task
planner's wait after an occupied goal). A standing robot retreats from a hand walking onto it
on fresh data, never moves on stale data, and otherwise holds exactly where it is.

The scene: the real World (pybullet), the real collision model; the hand follows a script.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hrc_domain.scene import default_cell
from hrc_domain.types import HumanArmsState
from hrc_motion.core.executor import ExecutorConfig
from hrc_motion.core.kinematics import solve_grasp_ik
from hrc_motion.core.robot_interface import InProcessRobot
from hrc_motion.core.stack import MotionStackConfig, build_executor, make_checker
from hrc_sim.core.human_motion import ReplayModel
from hrc_sim.core.world import World

SCENE = default_cell()
CLEAR = [[0.68, -0.33], [0.70, 0.34]]  # (left, right) hands, far from the robot
ONTO_GRIPPER = [[0.45, -0.25], [0.70, 0.34]]  # the left hand right under the gripper
STACK = MotionStackConfig(planning_iterations=3000, seed=3,
                          executor=ExecutorConfig(latency_charge="fixed"))


def hand_walks_onto_gripper() -> ReplayModel:
    """The left hand still until 0.3 s, then walking onto the gripper (arrives at 1.5 s)."""
    samples = [(0.0, CLEAR), (0.3, CLEAR), (1.5, ONTO_GRIPPER), (100.0, ONTO_GRIPPER)]
    return ReplayModel([t for t, _ in samples], np.array([h for _, h in samples], dtype=float))


Q_STAND = solve_grasp_ik((0.45, -0.25, 0.15), yaw=0.0).q


class RecordingRobot(InProcessRobot):
    """Records every configuration commanded, with the arms the robot saw then."""

    def __init__(self, world, stale_after: float = math.inf) -> None:
        super().__init__(world)
        self.commands: list[tuple[np.ndarray, HumanArmsState]] = []
        self.stale_after = stale_after
        self._frozen: HumanArmsState | None = None

    def human_arms(self):
        if self.now() < self.stale_after:
            return self.world.human_arms()
        if self._frozen is None:  # the observation freezes, its stamp 1 s old
            arms = self.world.human_arms()
            self._frozen = HumanArmsState(arms.stamp - 1.0, arms.capsules)
        return self._frozen

    def send(self, q_target) -> None:
        self.commands.append((np.array(q_target), self.world.human_arms()))
        super().send(q_target)


@pytest.fixture
def world():
    w = World(SCENE)
    w.reset(0, num_blocks=0, human_motion=hand_walks_onto_gripper())
    w.set_joint_positions(Q_STAND)
    yield w
    w.close()


def assert_only_accepted_configurations(robot: RecordingRobot) -> None:
    checker = make_checker(STACK)
    for q, arms in robot.commands:
        checker.set_obstacles(arms)
        assert checker.config_valid(q), "a configuration the checker rejects was commanded"


def test_holding_in_place_lets_the_hand_walk_into_the_robot(world):
    # What the task planner's wait did before the stand-by: the plain robot hold.
    robot = InProcessRobot(world)
    contacts = 0
    for _ in range(90):
        robot.hold()
        robot.tick()
        contacts += world.contacts_this_step() > 0
    assert contacts > 0 and world.safety.min_distance < 0.0


def test_stand_by_retreats_from_the_hand_walking_onto_the_robot(world):
    robot = RecordingRobot(world)
    result = build_executor(robot, STACK).stand_by(3.0)
    assert result.success and result.message == "stood by"
    assert result.ticks == 90 and result.replans == 0 and result.plan_requests == 0
    assert result.retreat_ticks > 0
    assert result.contacts == 0 and result.min_distance > 0.0
    assert world.safety.contact_events == 0 and world.safety.min_distance > 0.0
    assert_only_accepted_configurations(robot)


def test_stand_by_never_moves_on_stale_data(world):
    # The observation goes stale at 0.5 s, before the hand comes near: the robot holds.
    robot = RecordingRobot(world, stale_after=0.5)
    result = build_executor(robot, STACK).stand_by(2.0)
    assert result.retreat_ticks == 0 and abs(result.stale_ticks - 45) <= 1
    for q, _ in robot.commands:
        np.testing.assert_allclose(q, robot.commands[0][0])


def test_stand_by_with_the_hands_away_holds_in_place():
    w = World(SCENE)
    try:
        w.reset(0, num_blocks=0, human_model="static", static_positions=sum(CLEAR, []))
        w.set_joint_positions(Q_STAND)
        result = build_executor(InProcessRobot(w), STACK).stand_by(1.0)
        assert result.ticks == 30 and result.retreat_ticks == 0 and result.hold_ticks == 30
        assert np.max(np.abs(w.joint_positions() - Q_STAND)) < 1e-3
    finally:
        w.close()


@pytest.mark.parametrize("duration", [math.nan, math.inf, -1.0])
def test_stand_by_rejects_a_bad_duration(world, duration):
    with pytest.raises(ValueError, match="duration"):
        build_executor(InProcessRobot(world), STACK).stand_by(duration)


def test_stand_by_of_zero_seconds_does_nothing(world):
    result = build_executor(InProcessRobot(world), STACK).stand_by(0.0)
    assert result.ticks == 0 and result.success
