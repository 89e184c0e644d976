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
