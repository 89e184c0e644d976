"""HrcEnv's step logic (Algorithm 2's order, info, episode end) over scripted collaborators."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hrc_domain.types import Block, BlockState
from hrc_task_rl.core.env import HrcEnv
from hrc_task_rl.core.grid import ActionMap
from task_rl_scripted import ScriptedExecutor, StaticWorld


def make_env(**kwargs):
    world = StaticWorld()
    executor = ScriptedExecutor(world, kwargs.pop("fail", ()), kwargs.pop("fault", ()))
    return HrcEnv(world, executor, **kwargs), world, executor


def aim(block: Block) -> np.ndarray:
    return ActionMap().to_action(block.position[:2])


def test_checkers_pass_on_the_env_class():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env, _, _ = make_env()
    check_env(env, skip_render_check=True)
    sb3_check_env(make_env()[0], warn=True)


def test_reset_observation_and_seed_sequence():
    env, world, _ = make_env()
    obs, info = env.reset(seed=7)
    assert obs.shape == (3, 10, 10) and obs[0].sum() == 12 and obs[2].min() == -1
    assert info["episode_seed"] == 7 and info["episode_steps"] == 0
    env.reset()
    env.reset()
    again, _, _ = make_env()
    again.reset(seed=7)
    again.reset()
    again.reset()
    assert world.resets == again.world.resets and len(set(world.resets)) == 3
    with pytest.raises(ValueError):
        env.reset(seed=-1)


def test_step_before_reset_raises():
    env, _, _ = make_env()
    with pytest.raises(RuntimeError):
        env.step(np.zeros(2, dtype=np.float32))


def test_free_goal_executes_nearest_block():
    env, world, executor = make_env()
    env.reset(seed=1)
    target = world.blocks[0]
    obs, reward, terminated, truncated, info = env.step(aim(target) * 0.98)
    assert executor.executed == [0] and info["task_id"] == 0 and info["achieved"]
    assert info["replans"] == 1 and reward == pytest.approx(1.0 - 0.1 - info["distance"])
    assert obs[0].sum() == 11 and not terminated and not truncated


def test_occupied_action_point_executes_nothing_and_holds():
    env, _, executor = make_env(occupied_hold=2.5)
    env.reset(seed=1)
    _, reward, _, _, info = env.step(ActionMap().to_action((0.55, 0.0)))  # under the arm
    assert executor.executed == [] and executor.held == 2.5
    assert info["task_id"] == -1 and info["goal_collision"] and not info["achieved"]
    assert reward == pytest.approx(-1.0 - info["distance"])
    assert info["failures"] == 1 and info["goal_collisions"] == 1


def test_executor_goal_collision_counts_as_failure():
    env, world, executor = make_env(fail={3})
    env.reset(seed=1)
    _, reward, _, _, info = env.step(aim(world.blocks[3]))
    assert executor.executed == [3] and info["task_id"] == 3 and info["goal_collision"]
    assert executor.held == env.occupied_hold
    assert info["failures"] == 1 and 3 in world.blocks


def test_terminates_after_num_to_pick_and_truncates_at_limit():
    env, world, _ = make_env(num_to_pick=3, max_steps=5)
    env.reset(seed=2)
    free = [b for b in world.remaining_blocks() if abs(b.position[1]) > 0.1]
    for step, target in enumerate(free[:3]):
        _, _, terminated, truncated, info = env.step(aim(target))
        assert terminated == (step == 2) and not truncated
    assert info["picked"] == 3 and info["failures"] == 0 and info["replans_total"] == 3

    env.reset(seed=2)
    occupied = ActionMap().to_action((0.55, 0.0))
    for step in range(5):
        _, _, terminated, truncated, info = env.step(occupied)
        assert not terminated and truncated == (step == 4)
    assert info["failures"] == 5


def test_planner_view_matches_observation():
    env, world, _ = make_env()
    obs, _ = env.reset(seed=3)
    view = env.planner_view()
    np.testing.assert_array_equal(view.observation, obs)
    assert [b.id for b in view.blocks] == list(range(12))
    assert all(b.state == BlockState.ON_TABLE for b in view.blocks)


def test_executor_fault_truncates_the_episode():
    env, world, _ = make_env(fault={0})
    env.reset(seed=1)
    _, _, terminated, truncated, info = env.step(aim(world.blocks[0]))
    assert truncated and not terminated and info["executor_fault"]
    assert info["executor_faults"] == 1 and info["failures"] == 1 and not info["achieved"]
    _, info = env.reset(seed=2)
    assert info["executor_faults"] == 0


def test_a_block_pushed_out_of_the_workspace_is_no_longer_a_task():
    env, world, executor = make_env()
    env.reset(seed=1)
    pushed = world.blocks[0]
    world.blocks[0] = Block(0, (pushed.position[0], -0.42, 0.025), pushed.yaw, pushed.state)
    assert not env.scene.in_workspace(world.blocks[0].position[:2])
    obs, _, _, _, info = env.step(aim(pushed))  # aims where it was: the nearest task now
    assert info["task_id"] != 0 and executor.executed == [info["task_id"]]
    assert obs[0].sum() == 10  # the pushed block is not drawn (nor the one just picked)
    assert 0 not in [b.id for b in env.planner_view().blocks]
    for block_id in [i for i in world.blocks if i != 0]:
        world.blocks.pop(block_id)
    _, _, terminated, _, _ = env.step(np.zeros(2, dtype=np.float32))
    assert terminated  # only an unreachable block is left
