"""Bad input through DDS: sim_node (a real process, sync clock) under hypothesis samples.

One graph for the module. The sync clock makes "nothing happened" observable: the sim advances
one control period only when a command or tick acknowledgement for its current state is
accepted, and a successful reset also moves the clock (and re-scatters the blocks). So after a
batch of bad messages followed by one valid acknowledgement the clock must have advanced exactly
one period; after bad service calls not at all, with the task list unchanged.
"""

from __future__ import annotations

import numpy as np
import pytest
from fuzz_inputs import Tally, any_stamp, bad_gripper, bad_reset, bad_trajectory, trajectory
from hrc_domain.panda import ARM_JOINT_NAMES
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory

from hrc_interfaces.msg import TaskObjectArray
from hrc_interfaces.srv import GripperCommand, ResetEpisode

pytestmark = pytest.mark.graph

BATCHES = 8  # x BATCH messages per topic
BATCH = 5
CALLS = 30  # per service
PERIOD_NS = 33_333_333  # the sim's control period (1/30 s), nanoseconds


def through_dds(examples: int):
    return settings(max_examples=examples, deadline=None, database=None, derandomize=True,
                    suppress_health_check=list(HealthCheck))


def ns(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def arm(msg: JointState) -> np.ndarray:
    return np.array([msg.position[msg.name.index(n)] for n in ARM_JOINT_NAMES])


class SimView:
    """The peer's view of the sim: latest joint state and task list, and a 'settled' barrier."""

    def __init__(self, peer) -> None:
        self.peer = peer
        self.states = peer.collect(JointState, "/joint_states")
        self.tasks = peer.collect(TaskObjectArray, "/sim/tasks")
        self.trajectory_pub = peer.node.create_publisher(
            JointTrajectory, "/arm_controller/joint_trajectory", 10)
        self.ack_pub = peer.node.create_publisher(Header, "/sim/tick_ack", 10)
        self.gripper = peer.node.create_client(GripperCommand, "/gripper/command")
        self.reset = peer.node.create_client(ResetEpisode, "/sim/reset_episode")

    def settled(self, after: int) -> JointState:
        """The state once the sim waits again: a state newer than stamp ``after`` (ns) that it
        has re-published (sync mode re-sends the awaited state every 0.5 s)."""
        self.peer.wait_for(lambda: self.states and ns(self.states[-1]) > after, 20.0,
                           "a new sim state")
        latest = ns(self.states[-1])
        self.peer.wait_for(
            lambda: sum(ns(s) == latest for s in self.states[-20:]) >= 2
            or ns(self.states[-1]) != latest, 20.0, "the sim to wait for an acknowledgement")
        return self.states[-1]

    def call(self, client, request, attempts: int = 3):
        for attempt in range(attempts):  # a response right after discovery can be lost
            try:
                return self.peer.call(client, request, timeout=8.0)
            except AssertionError:
                if attempt == attempts - 1:
                    raise
        raise AssertionError("unreachable")


def test_sim_node_survives_bad_input_over_dds(ros_graph, ros_peer):
    tally = Tally()
    sim = SimView(ros_peer)
    proc = ros_graph.start("hrc_sim", "sim_node", params={
        "clock_mode": "sync", "camera_rate": 0.0, "markers_rate": 0.0})
    ros_peer.wait_for(lambda: sim.states and sim.tasks, 30.0, "the sim's first state")
    assert sim.call(sim.gripper, GripperCommand.Request(command=0, width=0.0)).success

    def hold_here(state: JointState) -> JointTrajectory:
        return trajectory([list(arm(state))], [1 / 30])

    @through_dds(BATCHES)
    @given(batch=st.lists(bad_trajectory(), min_size=BATCH, max_size=BATCH))
    def bad_trajectories_are_dropped(batch):
        before = sim.settled(-1)
        for msg in batch:
            tally.add("/arm_controller/joint_trajectory", msg)
            sim.trajectory_pub.publish(msg)
        sim.trajectory_pub.publish(hold_here(before))  # same publisher: delivered after them
        after = sim.settled(ns(before))
        assert ns(after) == ns(before) + PERIOD_NS, "a bad trajectory was acknowledged"
        assert np.allclose(arm(after), arm(before), atol=2e-3)

    @through_dds(BATCHES)
    @given(batch=st.lists(any_stamp, min_size=BATCH, max_size=BATCH))
    def foreign_acks_are_ignored(batch):
        before = sim.settled(-1)
        for stamp in batch:
            if stamp.sec * 10**9 + stamp.nanosec == ns(before):
                continue
            tally.add("/sim/tick_ack", stamp)
            sim.ack_pub.publish(Header(stamp=stamp))
        sim.ack_pub.publish(Header(stamp=before.header.stamp))
        assert ns(sim.settled(ns(before))) == ns(before) + PERIOD_NS

    @through_dds(CALLS)
    @given(request=bad_gripper())
    def bad_gripper_commands_are_refused(request):
        tally.add("/gripper/command", request)
        before = sim.states[-1]
        response = sim.call(sim.gripper, request)
        assert not response.success and response.message and response.held_id == -1
        assert ns(sim.states[-1]) == ns(before)

    @through_dds(CALLS)
    @given(request=bad_reset())
    def bad_resets_are_refused(request):
        tally.add("/sim/reset_episode", request)
        before_state, before_tasks = sim.states[-1], sim.tasks[-1]
        response = sim.call(sim.reset, request)
        assert not response.success and response.message and not response.tasks, response
        assert ns(sim.states[-1]) == ns(before_state)
        assert sim.tasks[-1].objects == before_tasks.objects

    bad_trajectories_are_dropped()
    foreign_acks_are_ignored()
    bad_gripper_commands_are_refused()
    bad_resets_are_refused()
    assert proc.poll() is None, proc.log_text()[-3000:]

    # Still serving: a valid reset, then a valid command advances the clock.
    response = sim.call(sim.reset, ResetEpisode.Request(seed=5))
    assert response.success and len(response.tasks) == 12
    before = sim.settled(-1)
    sim.trajectory_pub.publish(hold_here(before))
    assert ns(sim.settled(ns(before))) == ns(before) + PERIOD_NS
    log = proc.log_text()
    assert "dropping joint trajectory" in log and "reset rejected" in log
    print("\nsim_node over DDS\n" + tally.table())
    for name in ("/arm_controller/joint_trajectory", "/gripper/command", "/sim/reset_episode"):
        assert tally.count(name) >= 20, tally.table()
