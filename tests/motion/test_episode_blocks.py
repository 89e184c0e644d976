"""A whole in-process episode in which the robot used to throw and push blocks about.

Logical baseline, Gaussian arms, seed 1000 (hrc_task_rl.compare's first evaluation seed),
deterministic motion (an RRT* iteration budget, a fixed latency charge): the lift after a
grasp found its goal taken; the stand-by retreated sideways at grasp height,
dragging the held block through four others (two pushed out of the workspace at up to 2 m/s),
and the gripper then opened with the hand at 1 m/s. The out-of-workspace blocks stayed the
logical strategy's choice: 16 failures in 20 steps. With those fixed (a retreat near the table
prefers rising steps, ``sweep_height``, when they keep ``sweep_clearance``; a block is let go
only at rest; out-of-workspace blocks are no tasks), a failed grasp left the fingers closed and
the next descents pushed their blocks away: 20 failures, nothing picked. Now the gripper opens
after a failed grasp too, and the episode picks its 6 blocks.
"""

from __future__ import annotations

from hrc_domain.types import BlockState
from hrc_graph_run import DETERMINISTIC_MOTION
from hrc_task_rl.core.inproc import make_inproc_env
from hrc_task_rl.core.rollout import run_episode
from hrc_task_rl.core.strategies import make_strategy

SEED = 1000


def test_no_block_is_pushed_out_of_the_workspace_and_the_episode_completes():
    env = make_inproc_env(human_model="gaussian", motion=dict(DETERMINISTIC_MOTION))
    try:
        strategy = make_strategy("logical", env.task.actions, env.goal_check, seed=SEED)
        summary = run_episode(env, strategy, SEED)
        blocks = env.world.world.all_blocks()
    finally:
        env.close()
    for block in blocks:
        assert block.state == BlockState.IN_BIN or env.scene.in_workspace(
            block.position[:2]), f"block {block.id} left the table workspace: {block.position}"
    assert summary.terminated and summary.picked == 6 and summary.contacts == 0
