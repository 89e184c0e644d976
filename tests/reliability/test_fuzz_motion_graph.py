"""Bad input through DDS: motion_server (a real process, with sim_node in sync mode) under
hypothesis samples on its actions (ExecuteTask, StandBy) and every topic it subscribes.

One graph for the module. The test peer plays the perception side: it publishes the task list
on /perception/tasks (valid, then bad ones) and bad messages on /joint_states, /sim/human_arms
(the server's arm input, ground truth) and /sim/safety next to the sim's own. Observable
contracts: a bad goal (a task or a stand-by) is ABORTED with a message and the robot does not
move (the sync sim's clock stands still); after bad task lists carrying id 999 the server
still knows exactly the last valid list (a goal for 999 is aborted as unknown, naming the known
ids); after everything a valid stand-by stands its ticks, and a valid task goal is accepted,
moves the robot and can be cancelled.
"""

from __future__ import annotations

import re
import time

import pytest
from action_client import ActionTestClient
from action_msgs.msg import GoalStatus
from fuzz_inputs import (
    Tally,
    arms_msg,
    bad_goal,
    bad_human_arms,
    bad_joint_state,
    bad_sim_safety,
    bad_stand_by,
    bad_task_list,
    capsule,
)
from geometry_msgs.msg import Point
from hrc_motion.ros.motion_server import PARAMETERS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from hrc_interfaces.action import ExecuteTask, StandBy
from hrc_interfaces.msg import HumanArms, SimSafety, TaskObject, TaskObjectArray

pytestmark = pytest.mark.graph

HANDS = [0.70, -0.34, 0.70, 0.34]  # static hands at the far corners of the table
POISON = 999
SAMPLES = 30


def through_dds(examples: int):
    return settings(max_examples=examples, deadline=None, database=None, derandomize=True,
                    suppress_health_check=list(HealthCheck))


def ns(msg: Clock) -> int:
    return msg.clock.sec * 10**9 + msg.clock.nanosec


@pytest.fixture
def client(ros_peer):
    motion_client = ActionTestClient(ros_peer, ExecuteTask, "/motion/execute_task",
                                     "fuzz_motion_client")
    yield motion_client
    motion_client.close()


@pytest.fixture
def stand_by_client(ros_peer):
    motion_client = ActionTestClient(ros_peer, StandBy, "/motion/stand_by",
                                     "fuzz_stand_by_client")
    yield motion_client
    motion_client.close()


def goal_for(task_id: int, x: float = 0.5, y: float = 0.0, z: float = 0.05) -> ExecuteTask.Goal:
    return ExecuteTask.Goal(task_id=task_id, target=Point(x=x, y=y, z=z))


def known_ids(message: str) -> list[int] | None:
    match = re.search(r"known ids: \[([0-9, ]*)\]", message)
    return None if match is None else [int(v) for v in match.group(1).split(",") if v.strip()]


def test_motion_server_survives_bad_input_over_dds(ros_graph, ros_peer, client,
                                                   stand_by_client):
    tally = Tally()
    states = ros_peer.collect(Clock, "/clock")  # the sim's time (the peer sends no /clock)
    sim_tasks = ros_peer.collect(TaskObjectArray, "/sim/tasks")
    publish = {topic: ros_peer.node.create_publisher(kind, topic, 10) for topic, kind in (
        ("/perception/tasks", TaskObjectArray), ("/joint_states", JointState),
        ("/sim/human_arms", HumanArms), ("/sim/safety", SimSafety))}
    motion = ros_graph.start("hrc_motion", "motion_server", params={
        "planner": "RRTConnect", "planning_iterations": 2000, "latency_charge": "fixed",
        "task_wait": 0.5}, remaps={"/perception/human_arms": "/sim/human_arms"})
    sim = ros_graph.start("hrc_sim", "sim_node", params={
        "clock_mode": "sync", "camera_rate": 0.0, "markers_rate": 0.0, "seed": 4,
        "num_blocks": 4, "human.model": "static", "human.static_positions": HANDS})
    client.wait_server()
    stand_by_client.wait_server()
    ros_peer.wait_for(lambda: states and sim_tasks, 60, "the sim's state and tasks")
    valid = TaskObjectArray(header=Header(frame_id="world"), objects=sim_tasks[-1].objects)
    ids = sorted(o.id for o in valid.objects)

    def known_after_barrier() -> list[int] | None:
        """Ids the server knows, from the abort of a goal for the poison id."""
        status, result = client.run(goal_for(POISON))
        assert status == GoalStatus.STATUS_ABORTED and f"unknown task id {POISON}" in (
            result.message), result.message
        return known_ids(result.message)

    deadline = time.monotonic() + 30
    while known_after_barrier() != ids:  # the first list may still be on its way
        assert time.monotonic() < deadline, "the server never took the valid task list"
        publish["/perception/tasks"].publish(valid)

    @through_dds(3)
    @given(batch=st.lists(bad_task_list(POISON), min_size=10, max_size=10),
           frames=st.lists(st.text(min_size=1, max_size=12).filter(lambda f: f != "world"),
                           min_size=3, max_size=3))
    def bad_task_lists_are_dropped(batch, frames):
        for msg in batch:
            tally.add("/perception/tasks", msg)
            publish["/perception/tasks"].publish(msg)
        for frame in frames:  # a valid list, but in another frame
            msg = TaskObjectArray(header=Header(frame_id=frame),
                                  objects=[*valid.objects, TaskObject(id=POISON)])
            tally.add("/perception/tasks", msg)
            publish["/perception/tasks"].publish(msg)
        assert known_after_barrier() == ids

    @through_dds(SAMPLES)
    @given(goal=bad_goal(known_ids=tuple(ids)))
    def bad_goals_are_aborted_without_motion(goal):
        tally.add("/motion/execute_task", goal)
        before = ns(states[-1])
        status, result = client.run(goal)
        assert status == GoalStatus.STATUS_ABORTED and not result.success and result.message
        assert ns(states[-1]) == before, "the robot moved for a bad goal"

    @through_dds(SAMPLES)
    @given(goal=bad_stand_by(PARAMETERS["max_stand_by"]))
    def bad_stand_bys_are_aborted_without_ticks(goal):
        tally.add("/motion/stand_by", goal)
        before = ns(states[-1])
        status, result = stand_by_client.run(goal)
        assert status == GoalStatus.STATUS_ABORTED and not result.success and result.message
        assert not result.fault and result.ticks == 0
        assert ns(states[-1]) == before, "the sim ticked for a bad stand-by"

    def dropped(topic: str, strategy):
        @through_dds(SAMPLES)
        @given(msg=strategy)
        def run(msg):
            tally.add(topic, msg)
            publish[topic].publish(msg)
        run()

    bad_task_lists_are_dropped()
    bad_goals_are_aborted_without_motion()
    bad_stand_bys_are_aborted_without_ticks()
    dropped("/joint_states", bad_joint_state())
    dropped("/sim/human_arms", bad_human_arms())
    dropped("/sim/human_arms", st.builds(lambda f: arms_msg([capsule()], frame_id=f),
                                         st.text(min_size=1, max_size=12).filter(
                                             lambda f: f != "world")))
    dropped("/sim/safety", bad_sim_safety())
    assert motion.poll() is None and sim.poll() is None, motion.log_text()[-3000:]

    # Still serving: a valid stand-by stands its ticks; a valid task goal is accepted,
    # moves the robot, and cancels cleanly.
    status, result = stand_by_client.run(StandBy.Goal(duration=0.2))
    assert status == GoalStatus.STATUS_SUCCEEDED and result.ticks == 6, result.message
    block = max(valid.objects, key=lambda o: o.pose.position.x)
    target = goal_for(block.id, block.pose.position.x, block.pose.position.y,
                      block.pose.position.z + 0.025)
    before = ns(states[-1])
    feedback: list = []
    handle = client.send(target, feedback)
    assert handle.accepted
    client.spin_until(lambda: feedback and ns(states[-1]) > before, 60, "the robot moving")
    cancel = handle.cancel_goal_async()
    client.spin_until(cancel.done, 30, "cancel response")
    status, _ = client.result(handle)
    assert status == GoalStatus.STATUS_CANCELED
    log = motion.log_text()
    for warning in ("dropping task list", "dropping /joint_states", "dropping human arms",
                    "dropping sim safety"):
        assert warning in log, warning
    print("\nmotion_server over DDS\n" + tally.table())
    for name in ("/perception/tasks", "/motion/execute_task", "/motion/stand_by",
                 "/joint_states",
                 "/sim/human_arms", "/sim/safety"):
        assert tally.count(name) >= 20, tally.table()
