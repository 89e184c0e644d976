"""The extra observation layers: each layer's values on scripted scenes, and the env's spaces."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hrc_domain.scene import default_cell
from hrc_domain.types import Block, Capsule, CapsuleKind, HumanArmsState, Side
from hrc_task_rl.core.goal_check import GripperColumnCheck
from hrc_task_rl.core.grid import WorkspaceGrid
from hrc_task_rl.core.observation import ExtraLayers, validate_layers

import hrc_task_rl

SCENE = default_cell()
GRID = WorkspaceGrid(SCENE)
CHECK = GripperColumnCheck(SCENE)
BLOCKS = (Block(0, (0.35, -0.30, 0.025)), Block(1, (0.50, 0.00, 0.025)))


def arms_over(xy, stamp) -> HumanArmsState:
    x, y = xy
    return HumanArmsState(stamp, (
        Capsule(Side.LEFT, CapsuleKind.CYLINDER, (x, y, 0.1), (x + 0.28, y, 0.1), 0.045),
        Capsule(Side.LEFT, CapsuleKind.SPHERE, (x, y, 0.1), (x, y, 0.1), 0.06)))


def test_verdict_marks_free_and_occupied_blocks_like_the_goal_check():
    layers = ExtraLayers(GRID, ("verdict",), CHECK, max_steps=20)
    arms = arms_over((0.50, 0.00), 0.0)  # on block 1
    layers.reset(arms)
    (verdict,) = layers.encode(BLOCKS, arms, steps_taken=0)
    assert verdict[GRID.cell_of(BLOCKS[0].position[:2])] == 1.0
    assert verdict[GRID.cell_of(BLOCKS[1].position[:2])] == -1.0
    assert np.count_nonzero(verdict) == 2
    assert [CHECK(b, arms) for b in BLOCKS] == [False, True]


def test_history_decays_with_the_arms_stamps_and_keeps_the_present():
    tau = 4.0
    layers = ExtraLayers(GRID, ("history", "steps_left"), CHECK, max_steps=20, history_tau=tau)
    first = arms_over((0.35, -0.30), 10.0)
    layers.reset(first)
    then = GRID.arm_cells(first, Side.LEFT)
    history, left = layers.encode(BLOCKS, first, steps_taken=0)
    assert np.all(history[then] == -1.0) and np.all(history[~then] == 0.0)
    assert np.all(left == 1.0)
    later = arms_over((0.70, 0.30), 12.0)  # 2 s later the arm works elsewhere
    layers.update(later)
    now = GRID.arm_cells(later, Side.LEFT)
    history, left = layers.encode(BLOCKS, later, steps_taken=5)
    assert np.all(history[now] == -1.0)
    assert np.allclose(history[then & ~now], -math.exp(-2.0 / tau))
    assert np.all(history[~(then | now)] == 0.0)
    assert np.allclose(left, 15 / 20)
    layers.reset(later)  # a new episode forgets the old one
    history, _ = layers.encode(BLOCKS, later, steps_taken=0)
    assert np.all(history[then & ~now] == 0.0)


def test_layer_names_are_validated():
    assert validate_layers("verdict,history") == ("verdict", "history")
    with pytest.raises(ValueError, match="unknown"):
        validate_layers(("verdict", "velocity"))
    with pytest.raises(ValueError, match="twice"):
        validate_layers(("history", "history"))
    with pytest.raises(ValueError, match="history_tau"):
        ExtraLayers(GRID, ("history",), CHECK, max_steps=20, history_tau=0.0)


def test_every_in_process_id_names_its_layers():
    assert hrc_task_rl.OBSERVATIONS["HrcTask-v0"] == ()  # the paper's grid stays
    assert hrc_task_rl.OBSERVATIONS["HrcTaskVerdictHistory-v0"] == ("verdict", "history")
    assert set(hrc_task_rl.OBSERVATIONS) == set(hrc_task_rl.ENV_IDS)
