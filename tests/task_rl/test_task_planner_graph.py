"""The task_planner node as a real process: bad parameters, waiting for an absent graph."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.graph


def test_exits_with_clear_message_when_sim_and_motion_server_are_absent(ros_graph):
    proc = ros_graph.start("hrc_task_rl", "task_planner",
                           params={"strategy": "random", "episodes": 1, "startup_timeout": 2.0})
    assert ros_graph.wait_any_exit(timeout=30.0) is proc
    log = proc.log_text()
    assert proc.poll() == 1, log
    assert "waiting for service /sim/reset_episode (sim_node)" in log
    assert "action /motion/execute_task (motion_server)" in log
    assert "gave up after 2 s" in log


def test_rejects_unknown_strategy(ros_graph):
    proc = ros_graph.start("hrc_task_rl", "task_planner", params={"strategy": "greedy"})
    assert ros_graph.wait_any_exit(timeout=30.0) is proc
    assert proc.poll() == 2
    assert "strategy must be one of" in proc.log_text()


@pytest.mark.slow
def test_completes_an_episode_with_the_shipped_policy(ros_graph, ros_peer):
    from hrc_interfaces.msg import StepRecord

    records = ros_peer.collect(StepRecord, "/task_planner/steps")
    ros_graph.start("hrc_sim", "sim_node",
                    params={"clock_mode": "sync", "camera_rate": 0.0, "markers_rate": 0.0})
    ros_graph.start("hrc_motion", "motion_server",
                    params={"planner": "RRTConnect", "planning_iterations": 2000,
                            "latency_charge": "fixed"},
                    remaps={"/perception/human_arms": "/sim/human_arms",
                            "/perception/tasks": "/sim/tasks"})
    planner = ros_graph.start("hrc_task_rl", "task_planner", params={
        "strategy": "ppo", "episodes": 1, "seed": 7, "num_to_pick": 2, "max_steps": 4})
    deadline_s = 600.0
    exited = ros_graph.wait_any_exit(timeout=deadline_s)
    assert exited is planner, "a node died or the episode did not finish: " + (
        exited.log_text()[-3000:] if exited else planner.log_text()[-3000:])
    assert planner.poll() == 0, planner.log_text()[-3000:]
    ros_peer.wait_for(lambda: len(records) >= 1, 10.0, "step records")
    steps = [r.step for r in records]
    assert steps == list(range(len(records))) and 1 <= len(records) <= 4
    assert all(r.episode == 0 and r.seed == 7 and r.strategy == "ppo" for r in records)
    picked = sum(r.achieved for r in records)
    assert picked == 2 or len(records) == 4
    for r in records:
        assert (r.task_id >= 0) or (r.goal_collision and not r.achieved)
        assert 0.30 <= r.action_x <= 0.70 and -0.35 <= r.action_y <= 0.35  # table, metres
    assert "episode 0 (seed 7, ppo)" in planner.log_text()
