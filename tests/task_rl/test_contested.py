"""The contested-first strategies: their choice in constructed situations, from perception only."""

from __future__ import annotations

import numpy as np
import pytest
from hrc_domain.scene import default_cell
from hrc_domain.types import Block, Capsule, CapsuleKind, HumanArmsState, Side
from hrc_task_rl.core.contested import CONTESTED_VARIANTS, ContestedParams, ContestedStrategy
from hrc_task_rl.core.goal_check import GripperColumnCheck
from hrc_task_rl.core.grid import ActionMap, WorkspaceGrid
from hrc_task_rl.core.strategies import CONTESTED_NAMES, PlannerView, make_strategy
from hrc_task_rl.core.task import nearest_block

SCENE = default_cell()
ACTIONS = ActionMap(SCENE)
CHECK = GripperColumnCheck(SCENE)
# Block 4 lies where the human works (around x 0.50, y 0.05); 1 and 6 are far from it.
BLOCKS = (Block(1, (0.35, -0.30, 0.025)), Block(4, (0.50, 0.00, 0.025)),
          Block(6, (0.65, 0.30, 0.025)))


def arms_at(stamp: float, hand_xy, forearm_to=None) -> HumanArmsState:
    """One left arm: the hand sphere at ``hand_xy`` (10 cm above the table), the forearm
    from there towards ``forearm_to`` (default: 30 cm towards +x, the human's side)."""
    hand = (*hand_xy, 0.10)
    end = (*(forearm_to or (hand_xy[0] + 0.30, hand_xy[1])), 0.10)
    return HumanArmsState(stamp, (Capsule(Side.LEFT, CapsuleKind.CYLINDER, hand, end, 0.045),
                                  Capsule(Side.LEFT, CapsuleKind.SPHERE, hand, hand, 0.06)))


class NoForecast:
    """A view's forecast slot that fails on any use: the strategy must not need one."""

    def __getattr__(self, name):
        raise AssertionError(f"the strategy used the forecast ({name})")


def view(arms, blocks=BLOCKS) -> PlannerView:
    return PlannerView(WorkspaceGrid(SCENE).encode(blocks, arms), tuple(blocks), arms,
                       forecast=NoForecast(), preview=None)


def chosen_id(action, blocks=BLOCKS) -> int:
    block, distance = nearest_block(ACTIONS.to_xy(action), blocks)
    assert distance < 1e-6  # it aims exactly at its block
    return block.id


# The hand worked over block 4 for three decisions, then moved back towards the person (+x):
# block 4 is free now, more than 30 cm from the hand, and 1, 6 were never reached.
HISTORY = [arms_at(0.0, (0.50, 0.02)), arms_at(6.0, (0.52, 0.06)), arms_at(12.0, (0.48, 0.04))]
NOW = arms_at(18.0, (0.85, 0.05))


def feed(strategy, history=HISTORY):
    for arms in history:
        strategy.act(view(arms))


@pytest.mark.parametrize("name", CONTESTED_NAMES)
def test_picks_the_contested_free_block_over_uncontested_ones(name):
    assert CHECK(BLOCKS[1], HISTORY[0]) and not CHECK(BLOCKS[1], NOW)
    assert not any(CHECK(b, NOW) for b in BLOCKS)
    strategy = make_strategy(name, ACTIONS, CHECK, max_steps=20)
    feed(strategy)
    assert chosen_id(strategy.act(view(NOW))) == 4


def test_the_choice_is_deterministic_and_reset_forgets_the_episode():
    first = ContestedStrategy(ACTIONS, CHECK)
    second = ContestedStrategy(ACTIONS, CHECK)
    sequence = [*HISTORY, NOW]
    picks = [chosen_id(first.act(view(a))) for a in sequence]
    assert picks == [chosen_id(second.act(view(a))) for a in sequence]
    first.reset(7)
    assert [chosen_id(first.act(view(a))) for a in sequence] == picks
    # Without the history the hand seen now, beside block 6, is where the human works.
    beside_6 = arms_at(18.0, (0.80, 0.25))
    assert not any(CHECK(b, beside_6) for b in BLOCKS)
    first.reset()
    assert chosen_id(first.act(view(beside_6))) == 6


def test_a_block_an_arm_is_near_now_waits_while_another_free_block_is_clear():
    def hand_on_block(block, arms):  # a check that lets a hand 8 cm away pass
        return any(np.linalg.norm(np.subtract(c.start[:2], block.position[:2])) < 0.05
                   for c in arms.capsules if c.kind == CapsuleKind.SPHERE)

    near = arms_at(18.0, (0.50, 0.08), forearm_to=(0.50, 0.40))
    assert not hand_on_block(BLOCKS[1], near)
    barred = ContestedStrategy(ACTIONS, hand_on_block, ContestedParams(clearance=0.10))
    feed(barred)
    assert chosen_id(barred.act(view(near))) != 4
    unbarred = ContestedStrategy(ACTIONS, hand_on_block, ContestedParams(clearance=0.0))
    feed(unbarred)
    assert chosen_id(unbarred.act(view(near))) == 4
    # Every free block near an arm: the bar is dropped rather than nothing taken.
    only = ContestedStrategy(ACTIONS, hand_on_block, ContestedParams(clearance=0.10))
    feed(only)
    assert chosen_id(only.act(view(near, BLOCKS[1:2])), BLOCKS[1:2]) == 4


def test_a_block_that_just_failed_is_passed_over_once_while_another_is_free():
    strategy = ContestedStrategy(ACTIONS, CHECK)
    feed(strategy)
    assert chosen_id(strategy.act(view(NOW))) == 4
    later = arms_at(24.0, (0.75, 0.05))  # block 4 still on the table: its task failed
    assert chosen_id(strategy.act(view(later))) != 4
    assert chosen_id(strategy.act(view(arms_at(30.0, (0.75, 0.05))))) == 4


def test_no_free_block_names_the_lowest_id():
    strategy = ContestedStrategy(ACTIONS, lambda block, arms: True)
    assert chosen_id(strategy.act(view(NOW))) == 1
    assert strategy.act(view(NOW, ())).shape == (2,)


def test_occupancy_counts_the_remembered_arm_states_with_decay():
    strategy = ContestedStrategy(ACTIONS, CHECK, ContestedParams(score="occupancy",
                                                                 occupancy_tau=6.0))
    feed(strategy, [*HISTORY, NOW])
    occupancy = strategy._occupancy(BLOCKS, 18.0)
    weights = np.exp(-np.array([18.0, 12.0, 6.0, 0.0]) / 6.0)
    np.testing.assert_allclose(occupancy, [0.0, weights[:3].sum() / weights.sum(), 0.0])


def test_every_name_has_parameters_and_bad_parameters_are_refused():
    assert tuple(CONTESTED_VARIANTS) == CONTESTED_NAMES
    for name in CONTESTED_NAMES:
        assert make_strategy(name, ACTIONS, CHECK).name == name
    with pytest.raises(ValueError, match="score"):
        ContestedParams(score="nearest")
    with pytest.raises(ValueError, match="clearance"):
        ContestedParams(clearance=-0.1)
    with pytest.raises(ValueError, match="occupancy_tau"):
        ContestedParams(occupancy_tau=0.0)


def test_on_the_twin_a_seed_gives_the_same_episode():
    from hrc_task_rl.compare import evaluate_strategy
    from hrc_task_rl.paired import PROTOCOL_MOTION

    env = {"physics": "kinematic", "num_to_pick": 2, "max_steps": 3, "motion": PROTOCOL_MOTION}
    first, second = (evaluate_strategy("contested", [4000], env) for _ in range(2))
    assert first == second
    episode = first[0]
    assert episode.strategy == "contested" and episode.contacts == 0
    assert episode.failures == episode.steps - episode.picked


def test_need_aware_risks_the_contested_block_only_when_the_uncontested_do_not_suffice():
    params = ContestedParams(score="occupancy", tie_break="arm_distance", need_aware=True)
    enough = ContestedStrategy(ACTIONS, CHECK, params, num_to_pick=2)  # 1 and 6 finish it
    feed(enough)
    assert chosen_id(enough.act(view(NOW))) in (1, 6)
    short = ContestedStrategy(ACTIONS, CHECK, params, num_to_pick=3)  # 4 is needed too
    feed(short)
    assert chosen_id(short.act(view(NOW))) == 4
    with pytest.raises(ValueError, match="uncontested_below"):
        ContestedParams(uncontested_below=1.5)
    with pytest.raises(ValueError, match="num_to_pick"):
        ContestedStrategy(ACTIONS, CHECK, params, num_to_pick=0)


def test_need_aware_reads_the_working_area_by_arm_distance_when_asked():
    params = ContestedParams(score="occupancy", tie_break="arm_distance", need_aware=True,
                             uncontested_beyond=0.25)
    enough = ContestedStrategy(ACTIONS, CHECK, params, num_to_pick=2)
    feed(enough)
    assert chosen_id(enough.act(view(NOW))) in (1, 6)
    short = ContestedStrategy(ACTIONS, CHECK, params, num_to_pick=3)
    feed(short)
    assert chosen_id(short.act(view(NOW))) == 4
    with pytest.raises(ValueError, match="uncontested_beyond"):
        ContestedParams(uncontested_beyond=0.0)
