"""The pieces the graph fault tests rely on, without a graph: the robot-fault result contract
between motion_server and the task planner, and the env's wait on a server that may vanish."""

from __future__ import annotations

import threading

import pytest
from hrc_motion.ros import conversions as motion_conversions
from hrc_task_rl.ros import conversions as task_conversions
from hrc_task_rl.ros.waiting import ServerLost, wait_future
from rclpy.task import Future

from hrc_interfaces.action import ExecuteTask


def test_a_robot_fault_result_reads_as_a_fault_outcome():
    result = motion_conversions.robot_fault_msg("no new /joint_states for 5.0 s")
    assert not result.success and result.fault
    assert result.message.startswith("robot not responding: ")
    assert motion_conversions.is_robot_fault(result)
    outcome = task_conversions.outcome_from_result(result)
    assert outcome.fault and not outcome.achieved and not outcome.goal_collision


@pytest.mark.parametrize("result", [
    motion_conversions.rejection_msg("unknown task id 3 (known ids: [0, 1])"),
    ExecuteTask.Result(success=False, message="transfer: timeout after 20.0 s"),
    ExecuteTask.Result(success=True, fault=True, message="a contradiction: success wins"),
    ExecuteTask.Result(success=False, message="robot not responding: words, not the flag"),
])
def test_other_results_are_not_faults(result):
    assert not motion_conversions.is_robot_fault(result)
    assert not task_conversions.outcome_from_result(result).fault


def test_wait_returns_the_result_of_a_done_future():
    future = Future()
    future.set_result(42)
    assert wait_future(future, 1.0, "a test", server_alive=lambda: False) == 42


def test_wait_raises_server_lost_when_the_server_leaves_the_graph():
    polls = []

    def alive() -> bool:
        polls.append(True)
        return len(polls) < 3  # present twice, then gone

    with pytest.raises(ServerLost, match="left the ROS graph while waiting for a test"):
        wait_future(Future(), 30.0, "a test", server_alive=alive, check_period=0.01)
    assert len(polls) == 4  # gone on two polls in a row


def test_one_missing_poll_is_not_a_lost_server():
    future = Future()
    answers = iter([True, False, True])  # one blip, then present until the answer

    def alive() -> bool:
        return next(answers, True)

    timer = threading.Timer(0.1, future.set_result, args=("answer",))
    timer.start()
    try:
        assert wait_future(future, 5.0, "a test", server_alive=alive,
                            check_period=0.01) == "answer"
    finally:
        timer.cancel()


def test_wait_times_out_with_the_server_present():
    with pytest.raises(TimeoutError, match="no answer from a test within 0.1 s"):
        wait_future(Future(), 0.1, "a test", server_alive=lambda: True, check_period=0.02)
