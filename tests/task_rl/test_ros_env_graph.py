"""HrcRosEnv against a real sim_node process: reset, observation, hold (sync-mode acks)."""

from __future__ import annotations

import numpy as np
import pytest
from hrc_sim.core.world import World
from hrc_task_rl.core.grid import WorkspaceGrid
from hrc_task_rl.core.inproc import WorldTaskView
from hrc_task_rl.ros.ros_env import HrcRosEnv

pytestmark = pytest.mark.graph


def test_reset_observes_the_same_scene_as_the_in_process_world(ros_graph, ros_peer):
    ros_graph.start("hrc_sim", "sim_node", params={"clock_mode": "sync", "camera_rate": 0.0})
    env = HrcRosEnv(ros_peer.node, goal_check="column", timeout=30.0)
    obs, info = env.reset(seed=17)
    assert info["episode_seed"] == 17
    blocks = env.world.remaining_blocks()
    assert [b.id for b in blocks] == list(range(12))

    world = World()
    try:
        twin = WorldTaskView(world)
        twin.reset(17)
        expected = twin.remaining_blocks()
        for got, want in zip(blocks, expected, strict=True):
            np.testing.assert_allclose(got.position, want.position, atol=1e-6)
        arms, twin_arms = env.world.human_arms(), twin.human_arms()
        for got, want in zip(arms.capsules, twin_arms.capsules, strict=True):
            assert (got.side, got.kind) == (want.side, want.kind)
            np.testing.assert_allclose(got.start, want.start, atol=1e-6)
            np.testing.assert_allclose(got.end, want.end, atol=1e-6)
        np.testing.assert_array_equal(obs, WorkspaceGrid().encode(expected, twin_arms))
    finally:
        world.close()


def test_hold_advances_the_sync_sim_by_acknowledging_ticks(ros_graph, ros_peer):
    ros_graph.start("hrc_sim", "sim_node", params={"clock_mode": "sync", "camera_rate": 0.0})
    env = HrcRosEnv(ros_peer.node, goal_check="column", timeout=30.0)
    env.reset(seed=2)
    before = env.world.human_arms().stamp
    env.executor.hold(0.5)
    state = env.executor._state.value[0]
    assert state >= before + 0.5 - 1e-6
    assert env.world.human_arms().stamp > before  # the human moved on with the clock
