"""Fixtures for the hrc_sim tests: one shared World and a small IK helper.

ROS domains come from the shared `domain_id` fixture (tests/conftest.py: lock-file claims).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hrc_domain.panda import Q_HOME, Q_MAX, Q_MIN
from hrc_sim.core.world import GRASP_TARGET_LINK, World


@pytest.fixture(scope="module")
def world():
    """A World shared by a module's tests; every test calls reset(seed) itself."""
    sim = World()
    yield sim
    sim.close()


@pytest.fixture
def ik(world):
    """ik(position (3,), seed_q (7,)) -> q (7,): grasp target at position, gripper down.

    Uses PyBullet's IK from the seed, iterated and clipped to the official limits; restores the
    robot's configuration afterwards.
    """

    def solve(position, seed_q=Q_HOME) -> np.ndarray:
        pb = world.pb
        saved = world.joint_positions()
        down = pb.getQuaternionFromEuler((np.pi, 0.0, 0.0))
        q = np.array(seed_q, dtype=float)
        for _ in range(5):
            world.set_joint_positions(q)
            solution = pb.calculateInverseKinematics(
                world.robot_id, GRASP_TARGET_LINK, list(position), down,
                lowerLimits=list(Q_MIN) + [0.0, 0.0], upperLimits=list(Q_MAX) + [0.04, 0.04],
                jointRanges=list(Q_MAX - Q_MIN) + [0.04, 0.04],
                restPoses=list(Q_HOME) + [0.04, 0.04], maxNumIterations=200)
            q = np.clip(np.array(solution[:7]), Q_MIN, Q_MAX)
        world.set_joint_positions(saved)
        return q

    return solve


def run_until_idle(world, extra_ticks: int = 10, max_ticks: int = 2000) -> None:
    """Step until the running trajectory finished, then a few settling ticks."""
    for _ in range(max_ticks):
        if not world.trajectory_active():
            break
        world.step_control_period()
    for _ in range(extra_ticks):
        world.step_control_period()


CONFIG = Path(__file__).resolve().parents[2] / "hrc_sim" / "config" / "sim.yaml"


@pytest.fixture
def start_sim(ros_graph, ros_peer, domain_id):
    """start_sim(params) -> a test peer connected to a fresh sim_node process.

    FastDDS discovery on this machine occasionally never completes between two participants
    (seen ~1 in 20 pairs with localhost-only discovery, for 60 s and more). A connection is
    proven by /clock arriving and a harmless gripper round trip; otherwise the node and the
    peer are replaced (fresh participants), up to three attempts.
    """
    from rosgraph_msgs.msg import Clock

    from hrc_interfaces.srv import GripperCommand

    spare_peers = []

    def connected(peer) -> bool:
        clocks = peer.collect(Clock, "/clock")
        try:
            peer.wait_for(lambda: clocks, 10, "/clock")
            client = peer.node.create_client(GripperCommand, "/gripper/command")
            peer.call(client, GripperCommand.Request(command=GripperCommand.Request.OPEN), 5)
        except AssertionError:
            return False
        return True

    def start(params: dict, attempts: int = 3):
        peer = ros_peer
        for attempt in range(attempts):
            process = ros_graph.start("hrc_sim", "sim_node", label=f"sim_node_{attempt}",
                                      param_files=[str(CONFIG)], params=params)
            if connected(peer):
                return peer
            process.stop()
            peer = type(ros_peer)(domain_id, name=f"test_peer_{attempt + 1}")
            spare_peers.append(peer)
        raise AssertionError(f"sim_node unreachable over DDS in {attempts} attempts")

    yield start
    for peer in spare_peers:
        peer.close()
