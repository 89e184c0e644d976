"""Faults injected into the running ROS graph (real node processes, SIGKILL, restarts).

- motion_server killed during a task: the env (HrcRosEnv, what task_planner runs) and the
  task_planner node mark the step failed and the episode faulted once the server leaves the
  graph, keep running, and use the restarted server; killed during a hold (a StandBy goal),
  the hold fails as a fault in bounded time and the next hold uses the restarted server;
- sim_node killed during a task and restarted: motion_server aborts the goal with a clear
  "robot not responding" result, the env marks the step a fault, the next episode runs; a sim
  restarted between two steps faults the next step (its scene is a new one);
- the human-arm topic motion_server listens to goes quiet (perception stops): the robot holds
  within the configured obstacle age and resumes when data returns (sim in realtime mode).

A killed node leaves the graph of the others when its DDS lease expires (FastDDS default
20 s); these tests start the nodes with a 2 s lease (fastdds_short_lease.xml) so they stay
short; the killed nodes' FastDDS segments are removed at teardown (`shm_guard` checks that
none is left). The times printed are measurements (see bench/faults.py for the default lease), not
assertions.
"""

from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor

import pytest
from graph_faults import (
    MOVING,
    TRAJECTORY_TOPIC,
    ArmsRelay,
    RobotRecorder,
    action_for,
    clear_block,
    make_env,
    start_motion,
    start_sim,
    use_short_lease,
)

from hrc_interfaces.msg import StepRecord

# One rerun: on a machine shared with other DDS sessions, the test process's peer has been
# seen to miss a graph's data or a goal reply (rclpy #1123); a rerun gets a fresh graph on a
# fresh domain. A second failure fails the test.
pytestmark = [pytest.mark.graph, pytest.mark.flaky(reruns=1)]
NO_HANG = 60.0  # s: far below the env's 300 s task timeout, so a pass is no timeout's doing


def short_lease_env(ros_graph, ros_peer):
    """(robot command recorder, motion_server process, env reset to seed 4) on a graph whose
    nodes have a 2 s lease."""
    use_short_lease(ros_graph)
    robot = RobotRecorder(ros_peer)
    motion = start_motion(ros_graph)
    start_sim(ros_graph)
    env = make_env(ros_peer.node)
    env.reset(seed=4)
    return robot, motion, env


def motion_server_killed_during(ros_graph, ros_peer, robot, motion, call, moving: str):
    """Run ``call`` in a thread; once the robot is commanded, SIGKILL ``motion`` and restart
    it at once (as bring-up's restart-on-death does: the graph lists the new server while the
    dead one's lease runs, and the pending goal is still the dead one's). Returns (the call's
    result, seconds from the kill to that result)."""
    with ThreadPoolExecutor(1) as pool:
        running = pool.submit(call)
        ros_peer.wait_for(lambda: len(robot.commands) >= MOVING or running.done(), NO_HANG,
                          moving)
        assert not running.done(), "the call ended before the fault was injected"
        motion.kill()
        killed = time.monotonic()
        start_motion(ros_graph, label="motion_server_restarted")
        result = running.result(timeout=NO_HANG)
    return result, time.monotonic() - killed


def test_killed_motion_server_faults_the_step_and_the_env_uses_the_restarted_one(
        shm_guard, ros_graph, ros_peer):
    robot, motion, env = short_lease_env(ros_graph, ros_peer)
    block = clear_block(env)
    (_, _, terminated, truncated, info), after = motion_server_killed_during(
        ros_graph, ros_peer, robot, motion, lambda: env.step(action_for(env, block)),
        "the robot moving")
    print(f"step marked failed {after:.1f} s after SIGKILL (2 s lease)")
    assert info["executor_fault"] and truncated and not terminated
    assert not info["achieved"] and info["task_id"] == block.id and info["failures"] == 1

    env.reset(seed=5)
    block = clear_block(env)
    _, _, _, _, info = env.step(action_for(env, block))
    assert info["achieved"] and not info["executor_fault"] and info["executor_faults"] == 0


def test_killed_motion_server_faults_the_hold_and_the_next_hold_uses_the_restarted_one(
        shm_guard, ros_graph, ros_peer):
    robot, motion, env = short_lease_env(ros_graph, ros_peer)
    # A standing robot is commanded every tick too (it re-sends its hold target).
    held, after = motion_server_killed_during(ros_graph, ros_peer, robot, motion,
                                              lambda: env.executor.hold(30.0),
                                              "the robot standing by")
    assert held is False
    print(f"hold failed {after:.1f} s after SIGKILL (2 s lease)")
    assert env.executor.hold(0.5) is True and env.executor.last_hold.ticks == 15


def test_a_dead_server_still_listed_beside_its_restart_does_not_fault_the_next_step(
        ros_graph, ros_peer):
    """Killed between steps with its replacement already up (restart-on-death is that fast
    only in a test): the next goal is sent while both are listed, goes to the live one, and
    the dead one leaving the graph mid-task (2 s lease) is no fault."""
    use_short_lease(ros_graph)
    motion = start_motion(ros_graph)
    # The lease runs on the wall clock, so the task must too: a sync clock ticks as fast as
    # the graph computes, and a fast enough graph finished the task within the lease.
    start_sim(ros_graph, clock_mode="realtime")
    env = make_env(ros_peer.node)
    env.reset(seed=4)
    servers = "/motion/execute_task/_action/status"

    def listed() -> int:
        return len(ros_peer.node.get_publishers_info_by_topic(servers))

    # A slow robot at 30 ticks per wall second: the task outlasts the dead server's 2 s
    # lease by far.
    start_motion(ros_graph, label="motion_server_replacement", speed_scale=0.25,
                 max_duration=60.0)
    ros_peer.wait_for(lambda: listed() == 2, NO_HANG, "both motion servers")
    motion.kill()
    _, _, _, _, info = env.step(action_for(env, clear_block(env)))
    assert len(ros_peer.node.get_publishers_info_by_topic(servers)) == 1  # the lease ran out
    assert info["achieved"] and not info["executor_fault"]


def test_task_planner_survives_a_motion_server_restart(ros_graph, ros_peer):
    use_short_lease(ros_graph)
    records = ros_peer.collect(StepRecord, "/task_planner/steps")
    robot = RobotRecorder(ros_peer)
    motion = start_motion(ros_graph)
    start_sim(ros_graph)
    # The planner's first task takes ~1.5 s wall: the peer must see the robot's commands from
    # its start, or it may count the second episode's as the first's (seen under load).
    ros_peer.wait_for(lambda: robot.states and ros_peer.node.count_publishers(
        TRAJECTORY_TOPIC) >= 1, NO_HANG, "the sim's states and motion_server's commands")
    planner = ros_graph.start("hrc_task_rl", "task_planner", params={
        "strategy": "logical", "episodes": 2, "seed": 3, "num_blocks": 4, "num_to_pick": 1,
        "max_steps": 2, "human_model": "static"})
    ros_peer.wait_for(lambda: len(robot.commands) >= MOVING, NO_HANG, "the robot moving")
    assert not records, "the first task ended before the fault was injected"
    motion.kill()
    ros_peer.wait_for(lambda: records, NO_HANG, "the faulted step's record")
    assert records[0].episode == 0 and not records[0].achieved
    assert planner.poll() is None, planner.log_text()[-3000:]

    start_motion(ros_graph, label="motion_server_restarted")
    ros_peer.wait_for(lambda: planner.poll() is not None, 120.0,
                      lambda: "the planner's second episode:\n" + planner.log_text()[-3000:])
    log = planner.log_text()
    assert planner.poll() == 0, log[-3000:]
    assert "the server left the ROS graph while waiting for" in log
    assert "episode 0 (seed 3, logical): picked 0 in 1 steps" in log and "faults 1" in log
    episode_1 = [r for r in records if r.episode == 1]
    assert episode_1 and episode_1[-1].achieved, [(r.episode, r.achieved) for r in records]


def test_killed_sim_aborts_the_goal_cleanly_and_the_next_episode_runs(
        shm_guard, ros_graph, ros_peer):
    robot = RobotRecorder(ros_peer)
    motion = start_motion(ros_graph, state_timeout=2.0)
    sim = start_sim(ros_graph)
    env = make_env(ros_peer.node)
    env.reset(seed=4)
    block = clear_block(env)
    with ThreadPoolExecutor(1) as pool:
        task = pool.submit(env.executor.execute, block)
        ros_peer.wait_for(lambda: len(robot.commands) >= MOVING or task.done(), NO_HANG,
                          "the robot moving")
        assert not task.done(), "the task ended before the fault was injected"
        sim.kill()
        killed = time.monotonic()
        outcome = task.result(timeout=NO_HANG)
    print(f"goal aborted {time.monotonic() - killed:.1f} s after SIGKILL (state_timeout 2 s)")
    assert outcome.fault and not outcome.achieved
    assert outcome.message.startswith("robot not responding: no new /joint_states"), outcome
    assert motion.poll() is None, motion.log_text()[-3000:]

    start_sim(ros_graph, label="sim_node_restarted")
    env.reset(seed=6)
    block = clear_block(env)
    _, _, _, _, info = env.step(action_for(env, block))
    assert info["achieved"] and not info["executor_fault"]
    assert motion.poll() is None


def test_sim_restarted_between_steps_faults_the_next_step(ros_graph, ros_peer):
    """A sim restarted while no task runs is a new scene: the episode must not go on in it."""
    start_motion(ros_graph)
    sim = start_sim(ros_graph)
    env = make_env(ros_peer.node)
    env.reset(seed=4)
    _, _, _, _, info = env.step(action_for(env, clear_block(env)))
    assert info["achieved"]
    sim.kill()
    start_sim(ros_graph, label="sim_node_restarted")
    ros_peer.wait_for(env.executor.sim_restarted, NO_HANG, "the restarted sim's clock")
    _, _, terminated, truncated, info = env.step(action_for(env, clear_block(env)))
    assert info["executor_fault"] and truncated and not terminated and not info["achieved"]
    env.reset(seed=4)
    _, _, _, _, info = env.step(action_for(env, clear_block(env)))
    assert info["achieved"] and not info["executor_fault"]


def test_robot_holds_while_perception_is_silent_and_resumes(ros_graph, ros_peer):
    """Realtime sim (the robot's clock runs on): the last relayed arms are at t_last; the robot
    stops moving within max_obstacle_age (+ the arms wait and a tick) and resumes after."""
    max_age, arms_wait, period = 0.5, 0.25, 1.0 / 30.0
    relay = ArmsRelay(ros_peer)
    robot = RobotRecorder(ros_peer)
    start_motion(ros_graph, arms_topic="/test/human_arms", max_obstacle_age=max_age,
                 arms_wait=arms_wait)
    # Half speed: the relay runs in this (test) process, and on a loaded machine its latency in
    # sim time would otherwise eat into max_obstacle_age (the robot then, rightly, holds).
    start_sim(ros_graph, clock_mode="realtime", real_time_factor=0.5)
    env = make_env(ros_peer.node)
    env.reset(seed=4)
    block = clear_block(env)
    with ThreadPoolExecutor(1) as pool:
        task = pool.submit(env.executor.execute, block)
        ros_peer.wait_for(lambda: len(robot.commands) >= MOVING or task.done(), NO_HANG,
                          "the robot moving")
        assert not task.done(), "the task ended before perception stopped"
        first_silent = len(robot.commands)
        t_last = relay.stop()
        silent_until = t_last + 3.0
        ros_peer.wait_for(lambda: robot.now() >= silent_until, NO_HANG, "3 s of sim time")
        back = len(robot.commands)
        relay.resume()
        outcome = task.result(timeout=NO_HANG)
    # At most one new target per tick of robot time while the last arms are <= max_age old
    # (+2 in flight); after that the motion server only re-sends the held target.
    new = robot.new_targets(first_silent, back)
    assert not any(new[math.ceil(max_age / period) + 2:]), new
    last_new = max((i for i, flag in enumerate(new) if flag), default=-1)
    print(f"{last_new + 1} new targets after the last arms, then {len(new) - last_new - 1} "
          f"holds (max_obstacle_age {max_age} s)")
    # Within max_age (+ the arms wait of a stale tick and the settling of the position
    # controller) of sim time the robot is still.
    assert robot.motion_between(t_last + max_age + arms_wait + 0.3, silent_until) < 1e-3
    assert outcome.achieved, outcome.message
    assert robot.motion_between(silent_until, robot.now()) > 0.1  # it moved on afterwards
