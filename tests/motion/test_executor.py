"""re-RRT* executor (Algorithm 1) in scripted hrc_sim scenes: replans exactly when an arm moves
into the path, fails on an occupied goal, holds on stale data, never sends a rejected waypoint.

The scenes use the real World (pybullet), the real collision model and the real planner; the
human arms follow a scripted ReplayModel (a jump = two samples 1 ms apart).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
from hrc_domain.panda import QD_MAX
from hrc_domain.scene import default_cell
from hrc_domain.types import HumanArmsState
from hrc_motion.core.executor import ExecutorConfig, MoveResult, per_tick_waypoints
from hrc_motion.core.kinematics import grasp_pose, solve_grasp_ik
from hrc_motion.core.robot_interface import InProcessRobot
from hrc_motion.core.stack import MotionStackConfig, build_executor, make_checker
from hrc_sim.core.arms import arms_state
from hrc_sim.core.human_motion import ReplayModel
from hrc_sim.core.world import World

SCENE = default_cell()
START_EE = (0.45, -0.25, 0.15)
GOAL_EE = (0.45, 0.25, 0.15)
CLEAR = [[0.68, -0.33], [0.70, 0.34]]  # (left, right) hands, away from the robot's path
LEFT_IN_PATH = [[0.45, 0.0], [0.70, 0.34]]  # left hand right under the straight path
LEFT_ON_GOAL = [[0.45, 0.25], [0.70, 0.34]]


def q_at(position) -> np.ndarray:
    result = solve_grasp_ik(position, yaw=0.0)
    assert result.success, result.message
    return result.q


Q_START, Q_GOAL = q_at(START_EE), q_at(GOAL_EE)


def script(*samples) -> ReplayModel:
    """ReplayModel from (time s, (2, 2) hands) samples; a repeated time + 1 ms is a jump."""
    times = [t for t, _ in samples]
    return ReplayModel(times, np.array([hands for _, hands in samples], dtype=float))


def jump(t: float, before, after) -> ReplayModel:
    return script((0.0, before), (t, before), (t + 1e-3, after), (100.0, after))


class RecordingRobot(InProcessRobot):
    """InProcessRobot that records every new waypoint sent (not holds) with the arms then."""

    def __init__(self, world) -> None:
        super().__init__(world)
        self.sent: list[tuple[float, np.ndarray, object]] = []
        self._holding = False

    def send(self, q_target) -> None:
        if not self._holding:
            self.sent.append((self.now(), np.array(q_target), self.world.human_arms()))
        super().send(q_target)

    def hold(self) -> None:
        self._holding = True
        try:
            super().hold()
        finally:
            self._holding = False


class StaleRobot(RecordingRobot):
    """The human-arm observation freezes during [t0, t1): the one seen at t0, its stamp
    moved ``lag`` seconds further back."""

    def __init__(self, world, t0: float, t1: float, lag: float = 0.0) -> None:
        super().__init__(world)
        self.t0, self.t1, self.lag = t0, t1, lag
        self._frozen = None

    def human_arms(self):
        if self.t0 <= self.now() < self.t1:
            if self._frozen is None:
                arms = self.world.human_arms()
                self._frozen = HumanArmsState(arms.stamp - self.lag, arms.capsules)
            return self._frozen
        return self.world.human_arms()


STACK = MotionStackConfig(planning_iterations=3000, seed=3,
                          executor=ExecutorConfig(latency_charge="fixed", fixed_latency=0.1,
                                                  max_duration=8.0))


@pytest.fixture
def world():
    w = World(SCENE)
    yield w
    w.close()


def run_move(world, human, robot_class=RecordingRobot, stack=STACK, **robot_args):
    world.reset(0, num_blocks=0, human_motion=human)
    world.set_joint_positions(Q_START)
    robot = robot_class(world, **robot_args)
    executor = build_executor(robot, stack)
    result = executor.move_to(Q_GOAL)
    return result, robot


def assert_no_rejected_waypoint(robot: RecordingRobot, stack=STACK) -> None:
    checker = make_checker(stack)
    for _, q, arms in robot.sent:
        checker.set_obstacles(arms)
        assert checker.config_valid(q), "a waypoint the checker rejects was sent"


def test_clear_scene_reaches_goal_without_replanning(world):
    result, robot = run_move(world, script((0.0, CLEAR)))
    assert result.success, result.message
    assert result.replans == 0 and result.plan_requests == 1
    assert result.contacts == 0 and not result.goal_collision
    assert np.max(np.abs(world.joint_positions() - Q_GOAL)) <= 0.01
    assert np.linalg.norm(grasp_pose(world.joint_positions())[:3, 3] - GOAL_EE) < 0.01
    assert result.ee_path_length >= 0.5 - 1e-3  # at least the straight-line distance
    assert_no_rejected_waypoint(robot)


def test_arm_moving_into_path_triggers_exactly_one_replan(world):
    result, robot = run_move(world, jump(0.2, CLEAR, LEFT_IN_PATH))
    assert result.success, result.message
    assert result.replans == 1
    assert result.contacts == 0
    assert_no_rejected_waypoint(robot)


def test_arm_staying_out_of_path_never_replans(world):
    # The arm moves, but only between two places off the path: no replanning request.
    wander = script((0.0, CLEAR), (0.5, [[0.66, -0.30], [0.70, 0.34]]),
                    (1.0, CLEAR), (100.0, CLEAR))
    result, _ = run_move(world, wander)
    assert result.success, result.message
    assert result.replans == 0


def test_occupied_goal_fails_without_moving(world):
    result, robot = run_move(world, script((0.0, LEFT_ON_GOAL)))
    assert not result.success and result.goal_collision
    assert result.replans == 0 and result.plan_requests == 0
    assert robot.sent == []
    assert result.ee_path_length < 1e-3


def test_goal_inside_the_table_is_not_a_goal_collision(world):
    world.reset(0, num_blocks=0, human_motion=script((0.0, CLEAR)))
    world.set_joint_positions(Q_START)
    executor = build_executor(RecordingRobot(world), STACK)
    below_table = solve_grasp_ik((0.45, 0.0, -0.03), yaw=0.0)
    result = executor.move_to(below_table.q)
    assert not result.success and not result.goal_collision
    assert "table" in result.message


def test_goal_becoming_occupied_stops_the_move(world):
    result, robot = run_move(world, jump(0.4, CLEAR, LEFT_ON_GOAL))
    assert not result.success and result.goal_collision
    assert 0.4 <= result.duration < 0.5
    assert all(t < 0.41 for t, _, _ in robot.sent)


def test_stale_obstacle_data_holds_the_robot(world):
    result, robot = run_move(world, script((0.0, CLEAR)), StaleRobot, t0=0.2, t1=1.0)
    assert result.success, result.message
    age = STACK.executor.max_obstacle_age
    # Held from when the frozen observation got too old until fresh data came back.
    assert not any(0.2 + age + 0.04 < t < 1.0 for t, _, _ in robot.sent)
    assert result.stale_ticks == pytest.approx((1.0 - 0.2 - age) * 30, abs=2)


def test_stale_data_forever_means_holding_until_timeout(world):
    stack = MotionStackConfig(planning_iterations=3000, seed=3, executor=ExecutorConfig(
        latency_charge="fixed", max_duration=2.0))
    result, _ = run_move(world, script((0.0, CLEAR)), StaleRobot, stack=stack, t0=0.0, t1=99.0,
                         lag=1.0)
    assert not result.success and "timeout" in result.message
    assert result.plan_requests == 0
    assert np.max(np.abs(world.joint_positions() - Q_START)) < 1e-3


# A slow planner (3 s charged) keeps the robot holding at the start while a hand, first
# still, walks onto its gripper and stays there, or comes near and withdraws.
ONTO_GRIPPER = [[0.45, -0.25], [0.70, 0.34]]
NEAR_GRIPPER = [[0.52, -0.27], [0.70, 0.34]]
HAND_ONTO = script((0.0, CLEAR), (0.3, CLEAR), (1.5, ONTO_GRIPPER), (100.0, ONTO_GRIPPER))
HAND_NEAR = script((0.0, CLEAR), (0.3, CLEAR), (1.2, NEAR_GRIPPER), (1.8, NEAR_GRIPPER),
                   (2.4, CLEAR), (100.0, CLEAR))


def slow_planner_stack(retreat: bool) -> MotionStackConfig:
    return MotionStackConfig(planning_iterations=3000, seed=3, executor=ExecutorConfig(
        # 12 s: two 3 s plans, and the robot slows near the hand (speed and separation).
        latency_charge="fixed", fixed_latency=3.0, max_duration=12.0, retreat=retreat))


def test_without_retreat_a_hand_walks_into_the_holding_robot(world):
    result, robot = run_move(world, HAND_ONTO, stack=slow_planner_stack(retreat=False))
    assert result.contacts >= 1 or result.min_distance < 0.0
    assert result.retreat_ticks == 0
    assert_no_rejected_waypoint(robot, slow_planner_stack(False))


def test_retreat_keeps_clearance_from_a_hand_walking_into_the_holding_robot(world):
    stack = slow_planner_stack(retreat=True)
    result, robot = run_move(world, HAND_ONTO, stack=stack)
    assert result.contacts == 0 and result.min_distance > 0.0
    assert result.retreat_ticks > 0
    assert_no_rejected_waypoint(robot, stack)  # retreat steps included
    assert result.success, result.message  # around the hand, once the plan is in


def test_a_retreat_is_not_a_replanning_request(world):
    # The hand comes near and withdraws while the robot waits for its plan: it retreats and
    # then follows the plan it has, with no replanning request, like the robot that holds.
    results = {}
    for retreat in (False, True):
        results[retreat], robot = run_move(world, HAND_NEAR, stack=slow_planner_stack(retreat))
        assert_no_rejected_waypoint(robot, slow_planner_stack(retreat))
    held, retreated = results[False], results[True]
    assert retreated.success and held.success
    assert retreated.retreat_ticks > 0
    assert retreated.replans == held.replans == 0
    assert retreated.plan_requests == held.plan_requests == 1
    assert retreated.min_distance > held.min_distance


def test_stale_data_means_holding_even_when_a_hand_comes(world):
    # The observation is frozen and stale from the start: the robot never moves, no retreat.
    result, robot = run_move(world, HAND_ONTO, StaleRobot, stack=slow_planner_stack(True),
                             t0=0.0, t1=99.0, lag=1.0)
    assert result.retreat_ticks == 0 and result.plan_requests == 0
    assert robot.sent == []


def test_retreat_is_reproducible(world):
    first, _ = run_move(world, HAND_ONTO, stack=slow_planner_stack(True))
    second, _ = run_move(world, HAND_ONTO, stack=slow_planner_stack(True))
    assert (first.retreat_ticks, first.ticks, first.min_distance) == (
        second.retreat_ticks, second.ticks, second.min_distance)


def test_fixed_k_replans_regardless_of_the_scene(world):
    stack = MotionStackConfig(planning_iterations=3000, seed=3, executor=ExecutorConfig(
        strategy="fixed-k", replan_period=5, latency_charge="fixed", max_duration=8.0))
    result, robot = run_move(world, script((0.0, CLEAR)), stack=stack)
    assert result.success, result.message
    assert result.replans >= 2  # the clear scene needs none, fixed-k replans anyway
    assert_no_rejected_waypoint(robot, stack)


def test_same_seed_same_outcome(world):
    first, _ = run_move(world, jump(0.2, CLEAR, LEFT_IN_PATH))
    second, _ = run_move(world, jump(0.2, CLEAR, LEFT_IN_PATH))
    assert isinstance(first, MoveResult)
    assert (first.replans, first.ticks, first.ee_path_length) == (
        second.replans, second.ticks, second.ee_path_length)


def test_checker_sees_the_scripted_geometry():
    # Guards the scene of the tests above: the goal is free unless an arm is put on it.
    checker = make_checker(STACK)
    checker.set_obstacles(arms_state(np.array(CLEAR), SCENE, 0.0))
    assert checker.config_valid(Q_START) and checker.config_valid(Q_GOAL)
    checker.set_obstacles(arms_state(np.array(LEFT_ON_GOAL), SCENE, 0.0))
    assert not checker.config_valid(Q_GOAL)
    checker.set_obstacles(arms_state(np.array(LEFT_IN_PATH), SCENE, 0.0))
    straight = np.linspace(Q_START, Q_GOAL, 50)
    assert not np.all(checker.configs_valid(straight))


@pytest.mark.parametrize("bad", [dict(strategy="sometimes"), dict(lookahead=0),
                                 dict(replan_period=0), dict(max_obstacle_age=float("nan")),
                                 dict(speed_scale=0.0), dict(latency_charge="free"),
                                 dict(retreat_margin=-0.01), dict(retreat_speed_scale=1.5),
                                 dict(retreat_random_candidates=-1), dict(rejoin_patience=-1),
                                 dict(rejoin_patience=1.5), dict(max_human_speed=0.0),
                                 dict(max_human_speed=float("inf"))])
def test_config_rejects_bad_values(bad):
    with pytest.raises(ValueError):
        ExecutorConfig(**bad)


def test_per_tick_waypoints_respect_the_speed_limit():
    max_step = QD_MAX * 0.5 / 30
    path = np.array([Q_START, 0.5 * (Q_START + Q_GOAL) + 0.3, Q_GOAL])
    waypoints = per_tick_waypoints(path, max_step)
    steps = np.abs(np.diff(np.vstack([Q_START, waypoints]), axis=0))
    assert np.all(steps <= max_step + 1e-12)
    np.testing.assert_array_equal(waypoints[-1], Q_GOAL)
    assert per_tick_waypoints(np.array([Q_START, Q_START]), max_step).shape == (0, 7)


def _replanning_dilemma_bench():
    """bench/replanning_dilemma.py as a module (its seeded scenes, not its runner)."""
    path = Path(__file__).resolve().parents[2] / "bench" / "replanning_dilemma.py"
    spec = importlib.util.spec_from_file_location("replanning_dilemma", path)
    module = sys.modules.setdefault("replanning_dilemma", importlib.util.module_from_spec(spec))
    spec.loader.exec_module(module)  # its dataclasses need it in sys.modules
    return module


@pytest.mark.parametrize("seed", [7, 10])
def test_bench_seeds_where_an_arm_walked_into_the_holding_robot(world, seed):
    # bench/replanning_dilemma.py --deterministic, re-RRT*: on these seeds a Gaussian arm
    # walked into the robot while it held (2 contacts in 19 reaches); retreating avoids both.
    bench = _replanning_dilemma_bench()
    args = argparse.Namespace(
        sigma=0.08, resample_period=1.0, human_speed=0.3, inflation=0.02)
    (reach,) = bench.make_reaches([seed], SCENE, args)
    results = {}
    for retreat in (False, True):
        world.reset(seed, num_blocks=0, human_motion=bench.human_model(SCENE, args))
        world.set_joint_positions(reach.q_start)
        stack = MotionStackConfig(planning_iterations=2000, seed=seed + 1, executor=ExecutorConfig(
            latency_charge="fixed", fixed_latency=0.25, max_duration=15.0, retreat=retreat))
        robot = RecordingRobot(world)
        results[retreat] = build_executor(robot, stack).move_to(reach.q_goal)
        assert_no_rejected_waypoint(robot, stack)
    assert results[False].contacts >= 1  # the bug this guards against
    assert results[True].contacts == 0 and results[True].min_distance > 0.0
    assert results[True].retreat_ticks > 0 and results[True].success


def test_waiting_to_rejoin_after_a_retreat_replaces_replans_not_safety(world):
    # Bench seed 10: retreating off the plan, then replanning at once because the way back
    # was blocked, cost 3 replans; standing up to 45 ticks for the way back to clear costs
    # fewer, with no contact either way.
    bench = _replanning_dilemma_bench()
    args = argparse.Namespace(sigma=0.08, resample_period=1.0, human_speed=0.3, inflation=0.02)
    (reach,) = bench.make_reaches([10], SCENE, args)
    results = {}
    for patience in (0, 45):
        world.reset(10, num_blocks=0, human_motion=bench.human_model(SCENE, args))
        world.set_joint_positions(reach.q_start)
        stack = MotionStackConfig(planning_iterations=2000, seed=11, executor=ExecutorConfig(
            latency_charge="fixed", fixed_latency=0.25, max_duration=15.0,
            rejoin_patience=patience))
        robot = RecordingRobot(world)
        results[patience] = build_executor(robot, stack).move_to(reach.q_goal)
        assert_no_rejected_waypoint(robot, stack)
        assert results[patience].contacts == 0 and results[patience].success
    assert results[45].replans < results[0].replans


def test_hold_clips_a_measured_configuration_just_past_a_limit():
    """A joint measured 0.4 mrad past its limit is held at the limit, not commanded past it."""
    from hrc_domain.panda import Q_HOME, Q_MIN, within_limits
    from hrc_motion.core.robot_interface import hold_configuration

    measured = np.array(Q_HOME)
    measured[6] = Q_MIN[6] - 4e-4
    held = hold_configuration(measured)
    assert within_limits(held)
    assert held[6] == Q_MIN[6]
    np.testing.assert_array_equal(held[:6], measured[:6])


def test_a_reached_goal_is_reached_at_rest(world):
    result, _ = run_move(world, script((0.0, CLEAR)))
    assert result.success, result.message
    assert np.max(np.abs(world.joint_velocities())) < 0.1  # rad/s (settle_speed 0.05)


def test_come_to_rest_stops_a_moving_robot(world):
    world.reset(0, num_blocks=0, human_motion=script((0.0, CLEAR)))
    world.set_joint_positions(Q_START)
    robot = RecordingRobot(world)
    executor = build_executor(robot, STACK)
    path = per_tick_waypoints(np.vstack([Q_START, Q_GOAL]), executor.max_step)
    for q in path[:10]:  # ten ticks of full speed towards the goal
        robot.send(q)
        robot.tick()
    assert np.max(np.abs(world.joint_velocities())) > 0.5
    result = executor.come_to_rest()
    assert result.success and result.message == "at rest" and 0 < result.ticks <= 30
    assert np.max(np.abs(world.joint_velocities())) < 0.1


@pytest.mark.parametrize("height, prefers", [(0.05, True), (0.30, False)])
def test_near_the_table_a_retreat_prefers_rising_steps(world, height, prefers):
    # The checker does not model the blocks on the table: below sweep_height a retreat step
    # sideways would push them off it, so rising steps are preferred (retreat.choose_retreat).
    world.reset(0, num_blocks=0, human_motion=script((0.0, CLEAR)))
    executor = build_executor(RecordingRobot(world), STACK)
    q_now = q_at((0.5, 0.0, height))
    steps = np.random.default_rng(0).normal(size=(200, 7)) * 0.03
    rising = executor._rising_steps(q_now, steps)
    if not prefers:
        assert rising is None
        return
    assert 0 < rising.sum() < len(steps)
    grasp = grasp_pose(q_now)[:3, 3]
    moved = np.array([grasp_pose(q_now + step)[:3, 3] - grasp for step in steps])
    assert np.all(moved[rising, 2] > 0.0)
    assert np.all(np.hypot(moved[rising, 0], moved[rising, 1]) <= moved[rising, 2] * 1.1 + 1e-4)
    assert not np.any(rising & (moved[:, 2] < -1e-4))
