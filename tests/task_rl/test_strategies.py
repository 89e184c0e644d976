"""Each baseline's choice rule, and the PPO strategy wrapper."""

from __future__ import annotations

import numpy as np
import pytest
from hrc_domain.scene import default_cell
from hrc_domain.types import Block, Capsule, CapsuleKind, HumanArmsState, Side
from hrc_task_rl.core.goal_check import GripperColumnCheck
from hrc_task_rl.core.grid import ActionMap, WorkspaceGrid
from hrc_task_rl.core.strategies import (
    STRATEGY_NAMES,
    LogicalStrategy,
    PlannerView,
    PpoStrategy,
    RandomStrategy,
    SequentialStrategy,
    make_strategy,
)
from hrc_task_rl.core.task import nearest_block

SCENE = default_cell()
ACTIONS = ActionMap(SCENE)
BLOCKS = (Block(1, (0.35, -0.30, 0.025)), Block(4, (0.50, 0.00, 0.025)),
          Block(6, (0.65, 0.30, 0.025)), Block(9, (0.40, 0.25, 0.025)))
# One arm lying over block 4 (x 0.45..0.75 along y = 0).
ARMS = HumanArmsState(0.0, (
    Capsule(Side.LEFT, CapsuleKind.CYLINDER, (0.48, 0.0, 0.1), (0.76, 0.0, 0.1), 0.045),
    Capsule(Side.LEFT, CapsuleKind.SPHERE, (0.48, 0.0, 0.1), (0.48, 0.0, 0.1), 0.06)))


def view(blocks=BLOCKS, arms=ARMS) -> PlannerView:
    return PlannerView(WorkspaceGrid(SCENE).encode(blocks, arms), tuple(blocks), arms)


def chosen_id(action) -> int:
    assert action.shape == (2,) and np.all(np.abs(action) <= 1.0)
    block, distance = nearest_block(ACTIONS.to_xy(action), BLOCKS)
    assert distance < 1e-6  # a baseline aims exactly at its block
    return block.id


def test_sequential_takes_lowest_remaining_id():
    strategy = SequentialStrategy(ACTIONS)
    assert chosen_id(strategy.act(view())) == 1
    assert chosen_id(strategy.act(view(BLOCKS[1:]))) == 4  # even under the arm
    assert chosen_id(strategy.act(view(BLOCKS[2:]))) == 6


def test_random_covers_every_remaining_block_and_is_seeded():
    picks = [chosen_id(RandomStrategy(ACTIONS, seed).act(view())) for seed in range(60)]
    assert set(picks) == {1, 4, 6, 9}
    again = [chosen_id(RandomStrategy(ACTIONS, seed).act(view())) for seed in range(60)]
    assert picks == again
    strategy = RandomStrategy(ACTIONS, 0)
    first = [chosen_id(strategy.act(view())) for _ in range(10)]
    strategy.reset(0)
    assert [chosen_id(strategy.act(view())) for _ in range(10)] == first


def test_logical_never_picks_an_occupied_block_when_another_is_free():
    check = GripperColumnCheck(SCENE)
    assert check(BLOCKS[1], ARMS)  # the fixture really occupies block 4
    picks = {chosen_id(LogicalStrategy(ACTIONS, check, seed).act(view()))
             for seed in range(60)}
    assert picks == {1, 6, 9}


def test_logical_falls_back_to_any_block_when_all_are_occupied():
    strategy = LogicalStrategy(ACTIONS, lambda block, arms: True, seed=0)
    assert chosen_id(strategy.act(view())) in {1, 4, 6, 9}


def test_empty_block_list_gives_a_valid_action():
    for strategy in (RandomStrategy(ACTIONS, 0), SequentialStrategy(ACTIONS)):
        action = strategy.act(view(()))
        assert action.shape == (2,) and np.all(np.abs(action) <= 1)


class _FixedModel:
    """An SB3-like model (predict) that answers a fixed action outside the box."""

    def predict(self, observation, deterministic=False):
        assert observation.shape == (3, 10, 10) and deterministic
        return np.array([2.0, -0.5], dtype=np.float32), None


def test_ppo_strategy_clips_model_action():
    np.testing.assert_allclose(PpoStrategy(_FixedModel()).act(view()), (1.0, -0.5))
    with pytest.raises(FileNotFoundError):
        PpoStrategy("/nonexistent/model.zip")


def test_make_strategy_table():
    check = GripperColumnCheck(SCENE)
    for name in STRATEGY_NAMES:
        model = _FixedModel() if name == "ppo" else None
        assert make_strategy(name, ACTIONS, check, seed=0, model=model).name == name
    with pytest.raises(ValueError, match="needs a model"):
        make_strategy("ppo", ACTIONS, check)
    with pytest.raises(ValueError, match="unknown strategy"):
        make_strategy("greedy", ACTIONS, check)
