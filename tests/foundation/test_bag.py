"""Bags recorded from a live cross-process graph read back with the same content and QoS."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import yaml
from hrc_bag import BagRecorder, read_messages

pytestmark = pytest.mark.graph

PEER = Path(__file__).with_name("interface_peer.py")


def test_recorded_step_records_read_back_identically(shm_guard, ros_graph, ros_peer, tmp_path):
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from hrc_interfaces.msg import StepRecord

    ros_graph.start_command("interface_peer", [sys.executable, str(PEER)])
    bag_dir = tmp_path / "bag"
    recorder = BagRecorder(ros_peer.node, bag_dir,
                           {"/peer/out/StepRecord": "hrc_interfaces/msg/StepRecord"})
    qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
    echoed = ros_peer.collect(StepRecord, "/peer/out/StepRecord", qos)
    pub = ros_peer.node.create_publisher(StepRecord, "/peer/in/StepRecord", qos)
    probe = StepRecord(strategy="probe")
    ros_peer.wait_for(lambda: bool(echoed) or pub.publish(probe), 30, "peer discovery")
    sent = [StepRecord(episode=1, step=i, seed=5, strategy="logical", human_model="uniform",
                       action_x=0.1 * i, task_id=i, achieved=i % 2 == 0, replans=i,
                       reward=-0.5 * i, min_distance=0.02 * i) for i in range(20)]
    for record in sent:
        pub.publish(record)
    ros_peer.wait_for(lambda: sum(m.strategy == "logical" for m in echoed) == 20, 20,
                      "all 20 echoes")
    ros_peer.wait_for(lambda: recorder.counts["/peer/out/StepRecord"] >= len(echoed), 10,
                      "recorder caught up")
    recorder.close()

    read = [m for _, _, m in read_messages(bag_dir) if m.strategy == "logical"]
    assert [(m.step, m.task_id, m.achieved, m.replans) for m in read] == [
        (r.step, r.task_id, r.achieved, r.replans) for r in sent]
    assert [m.reward for m in read] == pytest.approx([r.reward for r in sent])

    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())
    metadata = info["rosbag2_bagfile_information"]
    assert metadata["storage_identifier"] == "mcap"
    topic = metadata["topics_with_message_count"][0]["topic_metadata"]
    assert topic["type"] == "hrc_interfaces/msg/StepRecord"
    offered = topic["offered_qos_profiles"]
    assert offered, "publisher QoS not recorded"
    assert offered[0]["reliability"] in (1, "reliable"), offered
