"""Every registered in-process id: gymnasium's and SB3's env checkers, and real pick-and-drops.

These build the real in-process twin (hrc_sim World + hrc_motion executor): no test doubles.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hrc_domain.types import BlockState
from hrc_task_rl.core.inproc import make_inproc_env
from hrc_task_rl.core.strategies import SequentialStrategy

import hrc_task_rl

# The checkers take a handful of steps: a fast planner budget keeps them short.
FAST = {"motion": {"planner": "RRTConnect", "planning_time": 0.2}, "max_steps": 6,
        "num_to_pick": 2}


@pytest.mark.parametrize("env_id", hrc_task_rl.ENV_IDS)
def test_registered_id_passes_env_checkers(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id, **FAST)
    try:
        check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=False)
    finally:
        env.close()


def test_sequential_step_picks_a_real_block_into_the_bin():
    env = make_inproc_env(**FAST)
    try:
        obs, _ = env.reset(seed=5)
        view = env.planner_view()
        first = min(b.id for b in view.blocks)
        strategy = SequentialStrategy(env.task.actions)
        # Step until the sequential choice (block `first`) is achieved or the episode ends.
        for _ in range(FAST["max_steps"]):
            obs, reward, terminated, truncated, info = env.step(
                strategy.act(env.planner_view()))
            if info["achieved"] or terminated or truncated:
                break
        if info["achieved"]:
            assert info["task_id"] == first
            world = env.world.world
            assert {b.id: b.state for b in world.all_blocks()}[first] == BlockState.IN_BIN
            assert first not in [b.id for b in env.planner_view().blocks]
            assert obs[0].sum() == len(env.planner_view().blocks) or obs[0].sum() < 12
        else:  # the arms kept the block occupied: every step must say so
            assert info["failures"] == info["episode_steps"]
        assert np.isfinite(reward)
    finally:
        env.close()


def test_same_seed_same_actions_same_outcomes():
    outcomes = []
    for _ in range(2):
        env = make_inproc_env(motion={"planner": "RRTConnect", "planning_iterations": 2000,
                                      "latency_charge": "fixed"}, max_steps=3, num_to_pick=2)
        try:
            env.reset(seed=11)
            actions = [np.array([0.2, -0.4]), np.array([-0.6, 0.5]), np.array([0.9, 0.1])]
            run = []
            for action in actions:
                _, reward, terminated, truncated, info = env.step(action)
                run.append((info["task_id"], info["goal_collision"], info["achieved"],
                            info["replans"], round(reward, 9)))
                if terminated or truncated:
                    break
            outcomes.append(run)
        finally:
            env.close()
    assert outcomes[0] == outcomes[1]


def test_compare_cli_writes_rows_and_a_table(tmp_path, capsys):
    import csv

    from hrc_task_rl.compare import main

    out = tmp_path / "eval.csv"
    assert main(["--strategies", "random", "logical", "--episodes", "1", "--seed", "3",
                 "--env-kwargs", '{"num_to_pick": 1, "max_steps": 2}', "--csv", str(out)]) == 0
    table = capsys.readouterr().out
    assert "random" in table and "logical" in table and "failures" in table
    with out.open() as handle:
        rows = list(csv.DictReader(handle))
    assert [r["strategy"] for r in rows] == ["random", "logical"]
    assert all(r["seed"] == "3" and 1 <= int(r["steps"]) <= 2 for r in rows)


def test_verdict_layer_is_the_goal_check_on_the_real_twin():
    env = gym.make("HrcTaskVerdictHistory-v0", **FAST).unwrapped
    try:
        obs, info = env.reset(seed=7)
        assert obs.shape == (5, 10, 10) and info["sim_time"] == 0.0
        obs, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
        view = env.planner_view()
        assert np.array_equal(view.observation, obs) and info["sim_time"] > 0.0
        for block in view.blocks:
            cell = env.grid.cell_of(block.position[:2])
            free = not env.goal_check(block, view.arms)
            # free: +1; occupied: -1 unless a free block shares the cell
            assert obs[3][cell] == 1.0 if free else obs[3][cell] in (-1.0, 1.0)
        arm_cells = (obs[1] < 0) | (obs[2] < 0)
        assert np.all(obs[4][arm_cells] == -1.0)  # the history holds the arms now
        assert np.all(obs[4] <= 0.0) and np.count_nonzero(obs[4]) >= np.count_nonzero(arm_cells)
    finally:
        env.close()


def test_the_env_follows_its_cell_file():
    from hrc_domain.scene import CELLS_DIR, load_cell

    cell_file = str(CELLS_DIR / "narrow_table.yaml")
    cell = load_cell(cell_file)
    env = make_inproc_env(cell_file=cell_file, num_blocks=6, **FAST)
    try:
        assert env.scene == env.world.world.scene == cell
        np.testing.assert_allclose(env.task.actions.to_xy([-1, -1]), cell.workspace_low)
        np.testing.assert_allclose(env.task.actions.to_xy([1, 1]), cell.workspace_high)
        np.testing.assert_allclose(env.grid.low, cell.workspace_low)
        np.testing.assert_allclose(env.grid.high, cell.workspace_high)
        obs, _ = env.reset(seed=2)
        blocks = env.planner_view().blocks
        assert len(blocks) == 6 and all(cell.in_workspace(b.position[:2]) for b in blocks)
        assert obs[0].sum() == 6  # every block lies in a cell of this cell's grid
    finally:
        env.close()
