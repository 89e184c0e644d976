"""HrcRosEnv against real sim_node (and motion_server) processes: reset, observation, hold
(a StandBy goal to the motion server)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hrc_sim.core.world import World
from hrc_task_rl.core.grid import WorkspaceGrid
from hrc_task_rl.core.inproc import WorldTaskView
from hrc_task_rl.ros.ros_env import HrcRosEnv
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import hrc_task_rl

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


def test_hold_stands_the_robot_by_through_the_motion_server(ros_graph, ros_peer):
    """A hold is one StandBy goal: the motion server stands ceil(duration / period) ticks,
    each one sync-sim tick, and the human moves on with the clock."""
    ros_graph.start("hrc_motion", "motion_server",
                    remaps={"/perception/human_arms": "/sim/human_arms",
                            "/perception/tasks": "/sim/tasks"})
    ros_graph.start("hrc_sim", "sim_node", params={"clock_mode": "sync", "camera_rate": 0.0})
    env = HrcRosEnv(ros_peer.node, goal_check="column", timeout=30.0)
    env.reset(seed=2)
    before = env.world.human_arms().stamp
    assert env.executor.hold(0.5) is True
    assert env.executor.last_hold.ticks == 15 and env.executor.last_hold.success
    ros_peer.wait_for(lambda: env.executor._state.value[0] >= before + 0.5 - 1e-6, 10,
                      "the sim state after the stand-by")
    ros_peer.wait_for(lambda: env.world.human_arms().stamp > before, 10,
                      "the human moving on with the clock")


@pytest.mark.slow
# info["sim_time"] is the newest arms stamp at the step's end: through ROS it can differ by a
# control tick between two runs of the same seed (the env reads the arms once per step), and
# gymnasium's checker compares step infos exactly. Known, tracked in the ROS path's notes.
@pytest.mark.flaky(reruns=1)
def test_ros_env_passes_the_env_checkers(ros_graph, ros_peer):
    ros_graph.start("hrc_sim", "sim_node",
                    params={"clock_mode": "sync", "camera_rate": 0.0, "markers_rate": 0.0})
    ros_graph.start("hrc_motion", "motion_server",
                    params={"planner": "RRTConnect", "planning_iterations": 2000,
                            "latency_charge": "fixed"},
                    remaps={"/perception/human_arms": "/sim/human_arms",
                            "/perception/tasks": "/sim/tasks"})
    assert hrc_task_rl.ROS_ENV_IDS == ("HrcTaskRos-v0",)
    env = gym.make("HrcTaskRos-v0", node=ros_peer.node, num_to_pick=1, max_steps=2,
                   timeout=60.0).unwrapped
    assert isinstance(env, HrcRosEnv)
    # gymnasium's checker re-makes an env from its spec, deep-copying the kwargs; a Node cannot
    # be copied (and a second env on the graph would be a second client), so check this one.
    env.spec = None
    check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=False)


def test_the_ros_env_follows_its_cell_file(ros_peer):
    from hrc_domain.scene import CELLS_DIR, load_cell

    cell_file = str(CELLS_DIR / "narrow_table.yaml")
    cell = load_cell(cell_file)
    env = HrcRosEnv(ros_peer.node, goal_check="motion", cell_file=cell_file)
    assert env.scene == env.goal_check.scene == cell
    np.testing.assert_allclose(env.task.actions.to_xy([1, -1]),
                               (cell.workspace_high[0], cell.workspace_low[1]))
    np.testing.assert_allclose((env.grid.low, env.grid.high),
                               (cell.workspace_low, cell.workspace_high))
