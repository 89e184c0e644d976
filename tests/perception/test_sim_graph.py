"""perception_node in the ROS graph with sim_node: its tasks and arms match the sim's truth."""

from __future__ import annotations

import bisect
from pathlib import Path

import numpy as np
import pytest

from hrc_interfaces.msg import HumanArms, TaskObjectArray

pytestmark = pytest.mark.graph

ROOT = Path(__file__).resolve().parents[2]
SIM_CONFIG = ROOT / "hrc_sim" / "config" / "sim.yaml"
PERCEPTION_CONFIG = ROOT / "hrc_perception" / "config" / "perception.yaml"
ON_TABLE = 0


def key(stamp) -> tuple[int, int]:
    return stamp.sec, stamp.nanosec


def vec(point) -> np.ndarray:
    return np.array([point.x, point.y, point.z])


def start_graph(ros_graph, ros_peer, human_model: str):
    if not SIM_CONFIG.exists():
        pytest.skip("hrc_sim config not present")
    ros_graph.start("hrc_sim", "sim_node", param_files=[str(SIM_CONFIG)],
                    params={"camera_rate": 3.0, "human.model": human_model, "seed": 4})
    ros_graph.start("hrc_perception", "perception_node", param_files=[str(PERCEPTION_CONFIG)],
                    params={"use_sim_time": True})
    topics = {name: ros_peer.collect(kind, name) for name, kind in [
        ("/sim/tasks", TaskObjectArray), ("/sim/human_arms", HumanArms),
        ("/perception/tasks", TaskObjectArray), ("/perception/human_arms", HumanArms)]}
    topics["domain"] = ros_graph.env["ROS_DOMAIN_ID"]
    return topics


def processes_on_domain(domain: str) -> list[str]:
    """Command lines of this machine's processes running on ROS domain ``domain``."""
    found = []
    for proc in Path("/proc").iterdir():
        try:
            environ = (proc / "environ").read_bytes().split(b"\0")
            if f"ROS_DOMAIN_ID={domain}".encode() in environ:
                found.append((proc / "cmdline").read_bytes().replace(b"\0", b" ")[:80].decode())
        except (OSError, ValueError):
            continue
    return found


def wait_counts(ros_peer, topics, predicate, timeout, what) -> None:
    """wait_for, failing with how many messages each topic received and who shares the domain."""
    try:
        ros_peer.wait_for(predicate, timeout, what)
    except AssertionError as exc:
        counts = {name: len(messages) for name, messages in topics.items() if name != "domain"}
        domain = topics["domain"]
        raise AssertionError(f"{exc}; received {counts}; on domain {domain}: "
                             f"{processes_on_domain(domain)}") from None


def assert_arms_match_truth(topics, ros_peer, count: int) -> None:
    def pairs():
        truth = {key(m.header.stamp): m for m in list(topics["/sim/human_arms"])}
        return [(m, truth[key(m.header.stamp)]) for m in list(topics["/perception/human_arms"])
                if key(m.header.stamp) in truth]

    wait_counts(ros_peer, topics, lambda: len(pairs()) >= count, 60,
                f"{count} /perception/human_arms messages with their sim truth")
    for msg, reference in pairs():
        assert msg.source == HumanArms.SOURCE_PERCEPTION and msg.header.frame_id == "world"
        ours = {(c.side, c.kind): c for c in msg.capsules}
        theirs = {(c.side, c.kind): c for c in reference.capsules}
        assert ours.keys() == theirs.keys() and len(ours) == 4
        for index, capsule in ours.items():
            assert np.linalg.norm(vec(capsule.start) - vec(theirs[index].start)) < 0.005
            assert np.linalg.norm(vec(capsule.end) - vec(theirs[index].end)) < 0.005
            assert capsule.radius == pytest.approx(theirs[index].radius)


def perceived_vs_truth(topics, ros_peer, frames: int):
    """Pairs (perceived TaskObjectArray, the sim's TaskObjectArray in force at its stamp).

    sim_node publishes the task list when it changes (and as a slow heartbeat), so the truth
    of a frame is the newest list stamped at or before it.
    """
    def pairs():
        truth = sorted(((key(m.header.stamp), m) for m in list(topics["/sim/tasks"])),
                       key=lambda item: item[0])
        stamps = [stamp for stamp, _ in truth]
        found = []
        for m in list(topics["/perception/tasks"]):
            k = bisect.bisect_right(stamps, key(m.header.stamp)) - 1
            if k >= 0:
                found.append((m, truth[k][1]))
        return found

    wait_counts(ros_peer, topics, lambda: len(pairs()) >= frames, 60,
                f"{frames} perceived frames with their sim truth")
    return pairs()


def yaw(q) -> float:
    return float(2 * np.arctan2(q.z, q.w))


def test_tasks_and_arms_match_the_sim_with_the_human_away(ros_graph, ros_peer):
    topics = start_graph(ros_graph, ros_peer, "static")  # default static hands: out of view
    for perceived, truth in perceived_vs_truth(topics, ros_peer, 3):
        expected = {o.id: o for o in truth.objects if o.state == ON_TABLE}
        found = {o.id: o for o in perceived.objects}
        assert sorted(found) == sorted(expected) and len(found) == 12
        for block_id, obj in found.items():
            assert obj.state == ON_TABLE
            error = np.linalg.norm(vec(obj.pose.position) - vec(expected[block_id].pose.position))
            assert error < 0.003, f"block {block_id}: {error * 1000:.1f} mm"
            assert abs(yaw(obj.pose.orientation) - yaw(expected[block_id].pose.orientation)) \
                < np.deg2rad(3)
    assert_arms_match_truth(topics, ros_peer, 20)


def test_moving_arms_match_the_sim_and_no_block_is_misplaced(ros_graph, ros_peer):
    topics = start_graph(ros_graph, ros_peer, "gaussian")
    assert_arms_match_truth(topics, ros_peer, 40)
    for perceived, truth in perceived_vs_truth(topics, ros_peer, 3):
        expected = {o.id: o for o in truth.objects if o.state == ON_TABLE}
        # Seen or hidden under an arm, every perceived block is where the sim has it.
        for obj in perceived.objects:
            assert obj.id in expected
            error = np.linalg.norm(vec(obj.pose.position) - vec(expected[obj.id].pose.position))
            assert error < 0.003
        assert len(perceived.objects) >= 6  # arms cover some blocks, never most of them


def test_an_episode_reset_through_the_ros_env_clears_perceptions_old_layout(ros_graph, ros_peer):
    from hrc_task_rl.ros.ros_env import RosTaskWorld

    topics = start_graph(ros_graph, ros_peer, "static")
    perceived_vs_truth(topics, ros_peer, 2)  # the first layout (12 blocks) is tracked
    world = RosTaskWorld(ros_peer.node, "/perception/tasks", "/sim/human_arms", num_blocks=5,
                         num_to_pick=3, human_model="static", timeout=30.0)
    ros_peer.wait_for(lambda: world._perception_reset_client.service_is_ready(), 30,
                      "/perception/reset")
    before = {key(m.header.stamp) for m in list(topics["/perception/tasks"])}
    world.reset(seed=11)
    new_ids = {b.id for b in world._reset_blocks}
    assert len(new_ids) == 5

    def after_reset():
        # Frames of the new episode: the sim's own list of that stamp shows the new layout (a
        # frame stamped before the reset may still arrive after it).
        return [(m, t) for m, t in perceived_vs_truth(topics, ros_peer, 1)
                if key(m.header.stamp) not in before
                and {o.id for o in t.objects if o.state == ON_TABLE} == new_ids]

    wait_counts(ros_peer, topics, lambda: len(after_reset()) >= 2, 60,
                "perceived frames of the new layout")
    # Every list of the new episode shows the new layout only: no block of the old one lingers
    # for the tracker's gone_after while its marker is missing.
    for perceived, truth in after_reset():
        expected = {o.id: o for o in truth.objects if o.state == ON_TABLE}
        assert {o.id for o in perceived.objects} <= new_ids
        for obj in perceived.objects:
            error = np.linalg.norm(vec(obj.pose.position) - vec(expected[obj.id].pose.position))
            assert error < 0.003
