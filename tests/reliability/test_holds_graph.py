"""The robot holds (no new motion) through ROS: on stale obstacle data, when planning fails and
while a replan is in progress (motion_server + sim_node in sync mode: every control tick is
one JointTrajectory and one /joint_states, planning latency is charged as hold ticks, so the
ticks at which the robot may move are exact)."""

from __future__ import annotations

import math
import re
from concurrent.futures import ThreadPoolExecutor
from itertools import groupby

import numpy as np
import pytest
from graph_faults import MOVING, ArmsRelay, RobotRecorder, clear_block, make_env, start_motion
from graph_faults import start_sim as start_sync_sim

# One rerun: on a machine shared with other DDS sessions, the test process's peer has been
# seen to miss a graph's data or a goal reply (rclpy #1123); a rerun gets a fresh graph on a
# fresh domain. A second failure fails the test.
pytestmark = [pytest.mark.graph, pytest.mark.flaky(reruns=1)]
PERIOD = 1.0 / 30.0  # s, the sim's default control period
TIMEOUT = 60.0


def test_stale_obstacle_data_holds_the_robot_until_fresh_data_returns(ros_graph, ros_peer):
    max_age = 0.5
    relay = ArmsRelay(ros_peer)
    robot = RobotRecorder(ros_peer)
    start_motion(ros_graph, arms_topic="/test/human_arms", max_obstacle_age=max_age,
                 arms_wait=0.1)
    start_sync_sim(ros_graph)
    env = make_env(ros_peer.node)
    env.reset(seed=4)
    block = clear_block(env)
    with ThreadPoolExecutor(1) as pool:
        task = pool.submit(env.executor.execute, block)
        ros_peer.wait_for(lambda: len(robot.commands) >= MOVING or task.done(), TIMEOUT,
                          "the robot moving")
        assert not task.done(), "the task ended before the data went stale"
        first_stale = len(robot.commands)
        t_last = relay.stop()
        stale_until = t_last + 1.5
        ros_peer.wait_for(lambda: robot.now() >= stale_until, TIMEOUT, "1.5 s of sim time")
        fresh_again = len(robot.commands)
        relay.resume()
        outcome = task.result(timeout=TIMEOUT)
    # One command per tick. Those decided while the last arms were at most max_age old may
    # move the robot (plus the ones in flight when the relay stopped); every later one
    # re-sends the same target.
    fresh_ticks = math.ceil(max_age / PERIOD) + 2
    new = robot.new_targets(first_stale, fresh_again)
    assert len(new) >= fresh_ticks + 20
    assert not any(new[fresh_ticks:]), new
    # The robot then comes to rest (the position controller settles within a few ticks).
    assert robot.motion_between(t_last + max_age + 0.3, stale_until) < 1e-3
    assert outcome.achieved, outcome.message
    assert robot.motion_between(stale_until, robot.now()) > 0.1


# Seed 4 with 4 blocks: block 1 is picked, but the way from above it to the bin passes the
# static hands; with a one-iteration planner budget no path to the bin is ever found
# (checked in-process with the same World: 30 failed requests in 3 s, no retreat).
BLOCKING_HANDS = [0.45, 0.05, 0.55, -0.10]


def test_failing_planner_holds_the_robot_until_the_move_times_out(ros_graph, ros_peer):
    max_duration = 3.0
    robot = RobotRecorder(ros_peer)
    motion = start_motion(ros_graph, planning_iterations=1, fixed_latency=0.1,
                          max_duration=max_duration)
    start_sync_sim(ros_graph, hands=BLOCKING_HANDS)
    env = make_env(ros_peer.node, hands=BLOCKING_HANDS)
    env.reset(seed=4)
    block = next(b for b in env.world.remaining_blocks() if b.id == 1)
    outcome = env.executor.execute(block)
    assert not outcome.achieved and not outcome.goal_collision and not outcome.fault
    assert outcome.message.startswith(f"transfer: timeout after {max_duration:.1f} s"), outcome
    ros_peer.wait_for(lambda: "planning failures" in motion.log_text(), 10.0, "the task log")
    failures = int(re.search(r"task 1: .*planning failures (\d+)", motion.log_text()).group(1))
    assert failures >= 10
    # The transfer move is the last: its ticks (one command each) are the last max_duration
    # of robot time; every one of them re-sends the held target, and the robot is at rest
    # once the position controller has settled from the lift.
    ticks = math.floor(max_duration / PERIOD)
    assert len(robot.commands) > ticks
    assert not any(robot.new_targets(len(robot.commands) - ticks, len(robot.commands)))
    t_end = robot.now()
    assert robot.motion_between(t_end - max_duration + 0.3, t_end) < 1e-3


def test_robot_holds_while_each_replan_is_in_progress(ros_graph, ros_peer):
    """fixed-k replans every k following ticks whatever the scene; each request charges
    ceil(fixed_latency / period) ticks of holding."""
    k, latency = 5, 0.3
    latency_ticks = round(latency / PERIOD)
    robot = RobotRecorder(ros_peer)
    start_motion(ros_graph, strategy="fixed-k", replan_period=k, fixed_latency=latency)
    start_sync_sim(ros_graph)
    env = make_env(ros_peer.node)
    env.reset(seed=4)
    outcome = env.executor.execute(clear_block(env))
    assert outcome.achieved, outcome.message
    assert outcome.replans >= 5
    # One command per tick, in order; a tick "moves" when its target differs from the last.
    ros_peer.wait_for(lambda: len(robot.commands) > 100, 10.0, "the commands")
    steps = np.max(np.abs(np.diff(np.array(robot.commands), axis=0)), axis=1)
    moving = steps > 5e-3
    runs = [(bool(value), len(list(group))) for value, group in groupby(moving)]
    assert max(n for value, n in runs if value) <= k  # never more than k ticks unplanned
    holds = [n for value, n in runs if not value]
    assert sum(n >= latency_ticks for n in holds) >= outcome.replans
