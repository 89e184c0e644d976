"""The one-step lookahead (forked twin) and the rollout oracle built on it, on the real
in-process twin with the paired protocol's bit-repeatable motion settings."""

from __future__ import annotations

import numpy as np
import pytest
from hrc_domain.scene import default_cell
from hrc_domain.types import Block, HumanArmsState
from hrc_task_rl.core.goal_check import GripperColumnCheck
from hrc_task_rl.core.grid import ActionMap
from hrc_task_rl.core.inproc import make_inproc_env
from hrc_task_rl.core.lookahead import preview_step
from hrc_task_rl.core.strategies import LogicalStrategy, PlannerView, make_strategy
from hrc_task_rl.paired import PROTOCOL_MOTION

from hrc_task_rl import paired

SEED = 5003


@pytest.fixture(scope="module")
def env():
    env = make_inproc_env(motion=dict(PROTOCOL_MOTION), physics="kinematic")
    yield env
    env.close()


def test_a_previewed_step_is_the_step_taken_and_leaves_the_env_as_it_was(env):
    env.reset(seed=SEED)
    strategy = LogicalStrategy(env.task.actions, env.goal_check, seed=SEED)
    for _ in range(3):
        view = env.planner_view()
        action = strategy.act(view)
        q_before = env.world.world.joint_positions().copy()
        time_before = env.sim_time()
        previews = [preview_step(env, action) for _ in range(2)]
        # The parent is untouched by its children: same clock, same robot.
        assert env.sim_time() == time_before
        assert np.array_equal(env.world.world.joint_positions(), q_before)
        _, reward, terminated, _, info = env.step(action)
        for preview in previews:
            assert preview.achieved == info["achieved"]
            assert preview.reward == reward
            assert preview.replans == info["replans"]
            assert preview.contacts == info["contacts"]
            assert preview.terminated == terminated
            assert preview.duration == info["sim_time"] - time_before
        assert previews[0].duration > 0.5  # a real step: a pick-and-drop or a hold
        if terminated:
            break


def test_paired_runs_the_rollout_oracle_serially_only(capsys):
    with pytest.raises(SystemExit) as exit_info:
        paired.main(["--strategies", "logical,oracle_rollout", "--workers", "2"])
    assert exit_info.value.code == 2
    assert "--workers 1" in capsys.readouterr().err


def test_rollout_oracle_takes_an_achieving_block_when_one_exists(env):
    env.reset(seed=SEED)
    oracle = make_strategy("oracle_rollout", env.task.actions, env.goal_check)
    oracle.reset(SEED)
    view = env.planner_view()
    action = oracle.act(view)
    accessible = [b for b in view.blocks if not env.goal_check(b, view.arms)]
    assert oracle.previews == len(accessible) > 0
    outcomes = [preview_step(env, env.task.actions.to_action(b.position[:2]))
                for b in accessible]
    _, _, _, _, info = env.step(action)
    assert info["achieved"] == any(o.achieved for o in outcomes)
    if info["achieved"]:
        best = min(o.replans for o in outcomes if o.achieved)
        assert info["replans"] == best


def test_rollout_oracle_needs_the_twin():
    scene = default_cell()
    oracle = make_strategy("oracle_rollout", ActionMap(scene), GripperColumnCheck(scene))
    view = PlannerView(np.zeros((3, 10, 10), np.float32), (Block(0, (0.5, 0.0, 0.025)),),
                       HumanArmsState(0.0, ()))
    with pytest.raises(RuntimeError, match="lookahead"):
        oracle.act(view)
