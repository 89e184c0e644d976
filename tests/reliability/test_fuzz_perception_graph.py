"""Bad input through DDS: perception_node (a real process) under hypothesis samples on every
topic it subscribes: /human/skeleton, /camera/image_raw, /camera/camera_info, the camera pose.

One graph for the module; the test peer is the camera and the body tracker. The node runs with
``warn_period:=0`` so that every dropped message logs its warning: the test waits for that
line before the next input (the camera topics are best effort with depth 1, so an input sent
too soon after another could replace it unseen). Skeletons and images are then followed by a
valid one on the same topic, which must be answered; nothing may ever be published stamped
with a bad input's stamp (arms carried over from an earlier good skeleton keep that
skeleton's stamp, by contract). Stamps are the peer's clock, which is the node's. Every topic
is remapped under a private prefix: a stray graph left on the same domain (seen: an orphaned
bring-up test's nodes) must not answer in the node's place.
"""

from __future__ import annotations

import os

import pytest
from fuzz_inputs import (
    Tally,
    any_float,
    bad_camera_info,
    bad_image,
    bad_skeleton,
    skeleton,
)
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from hrc_domain.skeleton import BODY_18_NAMES
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from hrc_interfaces.msg import HumanArms, Skeleton, TaskObjectArray

pytestmark = pytest.mark.graph
SAMPLES = 30
PREFIX = f"/fuzz_{os.getpid()}"
TOPICS = {name: PREFIX + name for name in (
    "/human/skeleton", "/camera/image_raw", "/camera/camera_info", "/camera/pose",
    "/perception/human_arms", "/perception/tasks")}
N = len(BODY_18_NAMES)


def through_dds(examples: int):
    return settings(max_examples=examples, deadline=None, database=None, derandomize=True,
                    suppress_health_check=list(HealthCheck))


def ns(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def good_skeleton(stamp_ns: int) -> Skeleton:
    keypoints = [[0.6, 0.0, 0.3]] * N
    keypoints[3], keypoints[4] = [0.5, 0.2, 0.3], [0.7, 0.2, 0.3]  # right elbow, wrist
    keypoints[6], keypoints[7] = [0.5, -0.2, 0.3], [0.7, -0.2, 0.3]  # left
    return skeleton(keypoints, [1.0] * N, sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)


def camera_info(stamp_ns: int) -> CameraInfo:
    info = CameraInfo(width=64, height=48, distortion_model="plumb_bob",
                      k=[50.0, 0.0, 32.0, 0.0, 50.0, 24.0, 0.0, 0.0, 1.0], d=[0.0] * 5)
    info.header.stamp.sec, info.header.stamp.nanosec = stamp_ns // 10**9, stamp_ns % 10**9
    return info


def blank_image(stamp_ns: int) -> Image:
    image = Image(width=64, height=48, encoding="mono8", step=64, data=bytes(64 * 48))
    image.header.stamp.sec, image.header.stamp.nanosec = stamp_ns // 10**9, stamp_ns % 10**9
    return image


def test_perception_node_survives_bad_input_over_dds(ros_graph, ros_peer):
    tally = Tally()
    arms = ros_peer.collect(HumanArms, TOPICS["/perception/human_arms"])
    tasks = ros_peer.collect(TaskObjectArray, TOPICS["/perception/tasks"])
    node = ros_peer.node
    skeleton_pub = node.create_publisher(Skeleton, TOPICS["/human/skeleton"], 10)
    image_pub = node.create_publisher(Image, TOPICS["/camera/image_raw"], 10)
    info_pub = node.create_publisher(CameraInfo, TOPICS["/camera/camera_info"], 10)
    pose_pub = node.create_publisher(PoseStamped, TOPICS["/camera/pose"], QoSProfile(
        depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    proc = ros_graph.start("hrc_perception", "perception_node", params={
        "camera.pose_topic": TOPICS["/camera/pose"], "skeleton.frame_id": "world",
        "tasks.republish_period": 0.0, "warn_period": 0.0}, remaps={
        name: topic for name, topic in TOPICS.items() if name != "/camera/pose"})
    clock = node.get_clock()
    good_stamps: set[int] = set()
    bad_stamps: set[int] = set()
    bad_inputs: dict[int, object] = {}

    def now() -> int:
        return clock.now().nanoseconds

    def warns() -> int:
        return proc.log_text().count("[WARN]")

    def refused(publish, msg) -> None:
        """Publish ``msg`` and wait for the warning that says it was dropped."""
        count = warns()
        tries = 0
        while True:  # best effort: resend if it was lost on the way
            publish(msg)
            tries += 1
            try:
                ros_peer.wait_for(lambda: warns() > count, 2.0 if tries < 5 else 20.0,
                                  "the node's warning")
                return
            except AssertionError:
                if tries >= 5:
                    raise

    def barrier_skeleton() -> None:
        stamp = now()
        good_stamps.add(stamp)
        count = len(arms)
        skeleton_pub.publish(good_skeleton(stamp))
        ros_peer.wait_for(lambda: len(arms) > count and ns(arms[-1]) == stamp, 20.0,
                          "human arms from a valid skeleton")

    ros_peer.wait_for(lambda: node.count_subscribers(TOPICS["/human/skeleton"]) > 0, 30.0,
                      "perception_node's subscriptions")
    # The first messages after discovery may be lost: send until one is answered.
    ros_peer.wait_for(lambda: skeleton_pub.publish(good_skeleton(now())) or arms, 30.0,
                      "human arms from a first valid skeleton")
    good_stamps.update(ns(a) for a in arms)

    @through_dds(SAMPLES)
    @given(data=st.data())
    def bad_skeletons_are_dropped(data):
        stamp = now()
        msg = data.draw(bad_skeleton(sec=stamp // 10**9, nanosec=stamp % 10**9))
        kind = data.draw(st.sampled_from(("as drawn", "future", "stale", "frame")))
        if kind == "future":  # a well-formed skeleton from another clock
            msg = good_skeleton(stamp + 10**9 * data.draw(st.integers(1, 10**6)))
        elif kind == "stale":
            msg = good_skeleton(stamp - 10**9 * data.draw(st.integers(1, 10**6)))
        elif kind == "frame":
            msg = good_skeleton(stamp)
            msg.header.frame_id = data.draw(st.sampled_from(("camera", "map", "", "World")))
        tally.add("/human/skeleton", msg)
        bad_stamps.add(ns(msg))
        bad_inputs[ns(msg)] = msg
        refused(skeleton_pub.publish, msg)
        barrier_skeleton()

    @through_dds(SAMPLES)
    @given(msg=bad_image())
    def bad_images_are_dropped(msg):
        stamp = now()
        info_pub.publish(camera_info(stamp))  # keep a valid, fresh CameraInfo
        msg.header.stamp.sec, msg.header.stamp.nanosec = stamp // 10**9, stamp % 10**9 + 1
        tally.add("/camera/image_raw", msg)
        bad_stamps.add(ns(msg))
        bad_inputs[ns(msg)] = msg
        refused(image_pub.publish, msg)
        good_stamps.add(stamp + 2)
        count = len(tasks)
        image_pub.publish(blank_image(stamp + 2))
        ros_peer.wait_for(lambda: len(tasks) > count and ns(tasks[-1]) == stamp + 2, 20.0,
                          "a task list for the valid image")

    @through_dds(SAMPLES)
    @given(msg=bad_camera_info())
    def bad_camera_infos_are_refused(msg):
        tally.add("/camera/camera_info", msg)
        refused(info_pub.publish, msg)

    @through_dds(SAMPLES)
    @given(values=st.lists(any_float, min_size=7, max_size=7).filter(
        lambda v: not all(abs(x) < 1e3 for x in v)) | st.just([0.0] * 7),
        frame=st.sampled_from(("world", "camera", "")))
    def bad_camera_poses_are_refused(values, frame):
        msg = PoseStamped(header=Header(frame_id=frame), pose=Pose(
            position=Point(x=values[0], y=values[1], z=values[2]),
            orientation=Quaternion(x=values[3], y=values[4], z=values[5], w=values[6])))
        tally.add("camera pose", msg)
        refused(pose_pub.publish, msg)

    barrier_skeleton()
    bad_skeletons_are_dropped()
    # An image before any CameraInfo must wait for one; prime the camera with a valid frame.
    stamp = now()
    info_pub.publish(camera_info(stamp))
    ros_peer.wait_for(lambda: (image_pub.publish(blank_image(stamp)) or tasks), 20.0,
                      "a first task list")
    bad_images_are_dropped()
    bad_camera_infos_are_refused()
    bad_camera_poses_are_refused()
    assert proc.poll() is None, proc.log_text()[-3000:]

    # Still serving: a valid frame and a valid skeleton are answered.
    stamp = now()
    info_pub.publish(camera_info(stamp))
    count = len(tasks)
    ros_peer.wait_for(lambda: image_pub.publish(blank_image(stamp)) or (
        len(tasks) > count and ns(tasks[-1]) == stamp), 20.0, "a task list after it all")
    barrier_skeleton()
    leaked = sorted(bad_stamps & {ns(m) for m in [*arms, *tasks]})
    assert not leaked, f"published for bad inputs: {[bad_inputs[s] for s in leaked]}"
    log = proc.log_text()
    for warning in ("skeleton dropped", "image dropped", "invalid CameraInfo dropped",
                    "camera pose dropped"):
        assert warning in log, warning
    print("\nperception_node over DDS\n" + tally.table())
    for name in ("/human/skeleton", "/camera/image_raw", "/camera/camera_info", "camera pose"):
        assert tally.count(name) >= 20, tally.table()
