"""The oracle yardstick: its rule on scripted futures, and the fact it rests on — a seed's human
motion does not depend on the robot — on the real in-process twin (no test doubles there)."""

from __future__ import annotations

import numpy as np
import pytest
from hrc_domain.scene import default_cell
from hrc_domain.types import Block, Capsule, CapsuleKind, HumanArmsState, Side
from hrc_task_rl.core.goal_check import GripperColumnCheck
from hrc_task_rl.core.grid import ActionMap, WorkspaceGrid
from hrc_task_rl.core.inproc import make_inproc_env
from hrc_task_rl.core.oracle import OracleStrategy
from hrc_task_rl.core.strategies import PlannerView, SequentialStrategy, make_strategy
from hrc_task_rl.core.task import nearest_block

SCENE = default_cell()
ACTIONS = ActionMap(SCENE)
BLOCKS = (Block(0, (0.35, -0.30, 0.025)), Block(1, (0.50, 0.00, 0.025)),
          Block(2, (0.65, 0.30, 0.025)))
FAST = {"motion": {"planner": "RRTConnect", "planning_time": 0.2}}


def arms_over(xy, stamp=0.0) -> HumanArmsState:
    """One arm (hand sphere + forearm along +x) resting on table point ``xy``."""
    x, y = xy
    return HumanArmsState(stamp, (
        Capsule(Side.LEFT, CapsuleKind.CYLINDER, (x, y, 0.1), (x + 0.28, y, 0.1), 0.045),
        Capsule(Side.LEFT, CapsuleKind.SPHERE, (x, y, 0.1), (x, y, 0.1), 0.06)))


class ScriptedFuture:
    """A HumanForecast from a rule ``offset -> arms`` (the oracle's rule under test)."""

    def __init__(self, rule) -> None:
        self.rule = rule

    def arms_at(self, offsets):
        return [self.rule(float(t)) for t in offsets]


def oracle_choice(rule) -> int:
    oracle = OracleStrategy(ACTIONS, GripperColumnCheck(SCENE))
    view = PlannerView(WorkspaceGrid(SCENE).encode(BLOCKS, rule(0.0)), BLOCKS, rule(0.0),
                       ScriptedFuture(rule))
    block, distance = nearest_block(ACTIONS.to_xy(oracle.act(view)), BLOCKS)
    assert distance < 1e-6
    return block.id


def test_oracle_skips_a_block_the_arm_reaches_within_the_window():
    # Block 0 is free now, covered from 1 s on; 1 and 2 are never covered: 0 would fail.
    def rule(t):
        return arms_over((0.35, -0.30) if t >= 1.0 else (0.80, -0.45))
    assert oracle_choice(rule) == 1


def test_oracle_takes_the_contested_block_while_it_is_free():
    # Block 2 is free for the next 8 s, then the arm settles on it: take it now.
    def rule(t):
        return arms_over((0.65, 0.30) if t >= 8.0 else (0.80, -0.45))
    assert oracle_choice(rule) == 2


def test_oracle_without_a_free_window_takes_the_block_free_longest():
    # The left arm rests on block 0, the right on block 2; block 1 is covered from 0.5 s on.
    def rule(t):
        right = arms_over((0.65, 0.30)).capsules
        right = tuple(Capsule(Side.RIGHT, c.kind, c.start, c.end, c.radius) for c in right)
        left = arms_over((0.50, 0.00) if t >= 0.5 else (0.35, -0.30))
        return HumanArmsState(t, left.capsules + right)
    assert oracle_choice(rule) == 1


def test_oracle_does_not_repeat_a_block_that_failed_while_free():
    # Block 2 is contested (covered from 8 s on) and first choice; it stays on the table (a
    # failure the forecast does not explain): the next choice is another free block.
    def rule(t):
        return arms_over((0.65, 0.30) if t >= 8.0 else (0.80, -0.45))
    oracle = OracleStrategy(ACTIONS, GripperColumnCheck(SCENE))
    view = PlannerView(WorkspaceGrid(SCENE).encode(BLOCKS, rule(0.0)), BLOCKS, rule(0.0),
                       ScriptedFuture(rule))
    chosen = [nearest_block(ACTIONS.to_xy(oracle.act(view)), BLOCKS)[0].id for _ in range(3)]
    assert chosen[0] == 2 and 2 not in chosen[1:]
    oracle.reset(0)
    assert nearest_block(ACTIONS.to_xy(oracle.act(view)), BLOCKS)[0].id == 2


def test_oracle_needs_a_forecast():
    oracle = make_strategy("oracle", ACTIONS, GripperColumnCheck(SCENE))
    view = PlannerView(WorkspaceGrid(SCENE).encode(BLOCKS, arms_over((0.8, 0.0))), BLOCKS,
                       arms_over((0.8, 0.0)))
    with pytest.raises(RuntimeError, match="forecast"):
        oracle.act(view)


def record_hands(world, log: list) -> None:
    """Log (time, hand positions) after every control tick of ``world``."""
    tick = world.step_control_period

    def recording() -> None:
        tick()
        log.append((world.time, world.hand_positions()))
    world.step_control_period = recording


def test_human_trajectory_does_not_depend_on_the_robot_and_the_forecast_sees_it():
    env = make_inproc_env(**FAST)
    try:
        world = env.world.world
        env.reset(seed=4242)
        forecast = env.world.human_forecast()
        moving: list = []
        record_hands(world, moving)
        strategy = SequentialStrategy(env.task.actions)
        q_start = world.joint_positions()
        for _ in range(2):  # two pick-and-drops (or occupied holds): the robot moves
            env.step(strategy.act(env.planner_view()))
        moved = float(np.max(np.abs(world.joint_positions() - q_start)))
        standing: list = []
        del world.step_control_period
        env.reset(seed=4242)
        record_hands(world, standing)
        env.executor.pick_and_drop.executor.robot.hold()  # the robot stands still
        while len(standing) < len(moving):
            world.step_control_period()
        del world.step_control_period
    finally:
        env.close()
    assert moved > 0.1 and len(moving) > 60  # the robot really moved, for seconds
    for (t_move, hands_move), (t_stand, hands_stand) in zip(moving, standing, strict=True):
        assert t_move == t_stand
        assert np.array_equal(hands_move, hands_stand)
    offsets = [t for t, _ in moving[:90]]
    predicted = forecast.arms_at([t - forecast.start for t in offsets])
    for state, (t, hands) in zip(predicted, moving[:90], strict=True):
        assert state.stamp == pytest.approx(t, abs=1e-9)
        assert np.array_equal(np.array([state.hand_xy(Side.LEFT), state.hand_xy(Side.RIGHT)]),
                              hands)
