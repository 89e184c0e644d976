"""perception_node as a real process over DDS, fed by a test peer: outputs and bad input."""

from __future__ import annotations

import time

import cv2
import numpy as np
import pytest
from geometry_msgs.msg import Point
from hrc_domain.skeleton import ARM_KEYPOINTS, BODY_18_NAMES, LAYOUT_BODY_18
from hrc_domain.types import Side
from hrc_perception.core.camera import CameraModel
from perception_synthetic import render
from sensor_msgs.msg import CameraInfo, Image
from std_srvs.srv import Trigger

from hrc_interfaces.msg import HumanArms, Skeleton, TaskObjectArray

pytestmark = pytest.mark.graph

# The node's default camera.extrinsic is the sim's overhead camera; render with the same.
K = np.array([[800.0, 0, 319.5], [0, 800.0, 239.5], [0, 0, 1]])
SIM_POSE = np.array([[0, -1, 0, 0.5], [-1, 0, 0, 0], [0, 0, -1, 1.0], [0, 0, 0, 1.0]])
CAMERA = CameraModel(640, 480, K, [], SIM_POSE)
BLOCKS = [(0, (0.40, 0.10, 0.025), 0.3), (5, (0.60, -0.12, 0.025), -0.5),
          (9, (0.52, 0.25, 0.025), 0.1)]
ELBOW = {Side.LEFT: (0.95, -0.20, 0.10), Side.RIGHT: (0.95, 0.20, 0.10)}
WRIST = {Side.LEFT: (0.67, -0.20, 0.10), Side.RIGHT: (0.70, 0.05, 0.10)}


def camera_info(stamp, valid=True) -> CameraInfo:
    info = CameraInfo(width=640, height=480, distortion_model="plumb_bob", d=[0.0] * 5)
    info.header.stamp = stamp
    info.header.frame_id = "camera_optical"
    info.k = K.ravel().tolist() if valid else [0.0] * 9
    return info


def mono_image(stamp, blocks=BLOCKS) -> Image:
    grey = cv2.cvtColor(render(CAMERA, blocks, marker_length=0.0375), cv2.COLOR_BGR2GRAY)
    msg = Image(height=480, width=640, encoding="mono8", step=640, data=grey.tobytes())
    msg.header.stamp = stamp
    msg.header.frame_id = "camera_optical"
    return msg


def skeleton(stamp, layout=LAYOUT_BODY_18, nan=False) -> Skeleton:
    keypoints = np.zeros((len(BODY_18_NAMES), 3))
    confidences = np.zeros(len(BODY_18_NAMES))
    for side in Side:
        _, elbow, wrist = ARM_KEYPOINTS[side]
        keypoints[elbow], keypoints[wrist] = ELBOW[side], WRIST[side]
        confidences[[elbow, wrist]] = 0.95
    if nan:
        keypoints[:] = np.nan
    msg = Skeleton(layout=layout, keypoints=[Point(x=x, y=y, z=z) for x, y, z in keypoints],
                   confidences=confidences.tolist())
    msg.header.stamp = stamp
    msg.header.frame_id = "world"
    return msg


def publish_until(peer, publish, predicate, timeout, what, period=0.2):
    """Call publish() every `period` s until predicate() holds (publishers may be undiscovered)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        publish()
        try:
            peer.wait_for(predicate, period, what)
            return
        except AssertionError:
            continue
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


@pytest.fixture
def node_under_test(ros_graph, ros_peer):
    proc = ros_graph.start("hrc_perception", "perception_node")
    node = ros_peer.node
    pubs = {
        "image": node.create_publisher(Image, "/camera/image_raw", 5),
        "info": node.create_publisher(CameraInfo, "/camera/camera_info", 5),
        "skeleton": node.create_publisher(Skeleton, "/human/skeleton", 10),
    }
    tasks = ros_peer.collect(TaskObjectArray, "/perception/tasks")
    arms = ros_peer.collect(HumanArms, "/perception/human_arms")
    return proc, pubs, tasks, arms


def same_stamp(a, b) -> bool:
    return (a.sec, a.nanosec) == (b.sec, b.nanosec)


def test_tasks_and_arms_from_images_and_skeleton(node_under_test, ros_peer):
    proc, pubs, tasks, arms = node_under_test
    clock = ros_peer.node.get_clock()
    stamps = []

    def send_frame():  # image before its info, like sim_node: the node holds the image back
        stamp = clock.now().to_msg()
        stamps.append(stamp)
        pubs["image"].publish(mono_image(stamp))
        pubs["info"].publish(camera_info(stamp))

    publish_until(ros_peer, send_frame, lambda: tasks, 30, "/perception/tasks")
    msg = tasks[-1]
    assert any(same_stamp(msg.header.stamp, s) for s in stamps)
    assert msg.header.frame_id == "world"
    found = {o.id: o for o in msg.objects}
    assert sorted(found) == [0, 5, 9]
    for block_id, centre, yaw in BLOCKS:
        position = found[block_id].pose.position
        assert np.linalg.norm([position.x - centre[0], position.y - centre[1],
                               position.z - centre[2]]) < 0.003
        q = found[block_id].pose.orientation
        assert 2 * np.arctan2(q.z, q.w) == pytest.approx(yaw, abs=np.deg2rad(3))

    sent = []

    def send_skeleton():
        sent.append(skeleton(clock.now().to_msg()))
        pubs["skeleton"].publish(sent[-1])

    publish_until(ros_peer, send_skeleton, lambda: arms, 15, "/perception/human_arms")
    msg = arms[-1]
    assert msg.source == HumanArms.SOURCE_PERCEPTION
    assert any(same_stamp(msg.header.stamp, s.header.stamp) for s in sent)
    capsules = {(c.side, c.kind): c for c in msg.capsules}
    assert len(capsules) == 4
    left_cylinder = capsules[(Side.LEFT, 0)]
    assert [left_cylinder.start.x, left_cylinder.end.x] == pytest.approx([0.95, 0.67])
    assert capsules[(Side.LEFT, 1)].start.x == pytest.approx(0.59)
    assert proc.is_running()
    assert ros_peer.node.count_publishers("/perception/debug_image") == 0  # off by default

    # With no new frame the latest list is re-sent unchanged, with its own stamp (every frame
    # sent has a distinct stamp, so two messages sharing one means a re-send).
    def resent():
        seen = {}
        for m in list(tasks):
            stamp = (m.header.stamp.sec, m.header.stamp.nanosec)
            if stamp in seen:
                return seen[stamp], m
            seen[stamp] = m
        return None

    ros_peer.wait_for(resent, 10, "a re-sent task list")
    first, again = resent()
    assert first.objects == again.objects

    # A reset empties the task list: the next frame without blocks publishes none.
    before_reset = clock.now().to_msg()
    reply = ros_peer.call(ros_peer.node.create_client(Trigger, "/perception/reset"),
                          Trigger.Request())
    assert reply.success
    # A frame of the previous layout delivered late (stamped before the reset) is dropped.
    pubs["info"].publish(camera_info(before_reset))
    pubs["image"].publish(mono_image(before_reset))
    empty_stamps = []

    def send_empty_frame():
        empty_stamps.append(clock.now().to_msg())
        pubs["info"].publish(camera_info(empty_stamps[-1]))
        pubs["image"].publish(mono_image(empty_stamps[-1], blocks=[]))

    def after_reset():
        return [m for m in list(tasks)
                if any(same_stamp(m.header.stamp, s) for s in empty_stamps)]

    publish_until(ros_peer, send_empty_frame, after_reset, 15, "tasks after reset")
    assert all(m.objects == [] for m in after_reset())
    assert not [m for m in list(tasks) if same_stamp(m.header.stamp, before_reset)]


def test_debug_image_when_enabled(ros_graph, ros_peer):
    ros_graph.start("hrc_perception", "perception_node", params={"debug_image.enabled": True})
    node = ros_peer.node
    image_pub = node.create_publisher(Image, "/camera/image_raw", 5)
    info_pub = node.create_publisher(CameraInfo, "/camera/camera_info", 5)
    debug = ros_peer.collect(Image, "/perception/debug_image")

    def send_frame():
        stamp = node.get_clock().now().to_msg()
        info_pub.publish(camera_info(stamp))
        image_pub.publish(mono_image(stamp))

    publish_until(ros_peer, send_frame, lambda: debug, 30, "/perception/debug_image")
    assert (debug[0].width, debug[0].height, debug[0].encoding) == (640, 480, "bgr8")
    pixels = np.frombuffer(bytes(debug[0].data), np.uint8).reshape(480, 640, 3)
    # Detected outlines are drawn in pure green on a grey render.
    assert np.count_nonzero((pixels[..., 1] == 255) & (pixels[..., 0] == 0)) > 50


def test_bad_input_is_dropped_with_warnings_and_nothing_stale_is_published(
        node_under_test, ros_peer):
    proc, pubs, tasks, arms = node_under_test
    clock = ros_peer.node.get_clock()

    def wait_log(fragment, publish):
        publish_until(ros_peer, publish, lambda: fragment in proc.log_text(), 30,
                      f"log line '{fragment}'")

    # Images before any CameraInfo.
    wait_log("no valid CameraInfo", lambda: pubs["image"].publish(mono_image(
        clock.now().to_msg())))
    # An invalid CameraInfo.
    wait_log("invalid CameraInfo", lambda: pubs["info"].publish(camera_info(
        clock.now().to_msg(), valid=False)))
    bad_stamps = []

    def bad_image(encoding="mono8", empty=False):
        msg = mono_image(clock.now().to_msg())
        msg.encoding = encoding
        if empty:
            msg.width = msg.height = msg.step = 0
            msg.data = []
        bad_stamps.append(msg.header.stamp)
        pubs["info"].publish(camera_info(msg.header.stamp))
        pubs["image"].publish(msg)

    # Valid intrinsics now, but broken images.
    wait_log("unsupported image encoding", lambda: bad_image("32FC1"))
    wait_log("empty image", lambda: bad_image(empty=True))
    # Two blocks carrying the same marker id: id 5 is ambiguous, the other blocks still count.
    duplicate = BLOCKS + [(5, (0.35, -0.25, 0.025), 0.0)]
    def duplicate_image():
        stamp = clock.now().to_msg()
        pubs["info"].publish(camera_info(stamp))
        pubs["image"].publish(mono_image(stamp, duplicate))

    wait_log("seen more than once", duplicate_image)
    # Skeletons: NaN keypoints, unknown layout, stale stamp.
    wait_log("non-finite", lambda: pubs["skeleton"].publish(
        skeleton(clock.now().to_msg(), nan=True)))
    wait_log("unknown skeleton layout", lambda: pubs["skeleton"].publish(
        skeleton(clock.now().to_msg(), layout="ZED_BODY_34")))
    old = clock.now().nanoseconds * 1e-9 - 5.0
    wait_log("s old", lambda: pubs["skeleton"].publish(skeleton(
        type(clock.now().to_msg())(sec=int(old), nanosec=0))))

    assert proc.is_running()
    assert arms == [], "no arms may come out of NaN, unknown-layout or stale skeletons"
    for msg in tasks:
        assert not any(same_stamp(msg.header.stamp, s) for s in bad_stamps)
        assert 5 not in {o.id for o in msg.objects}
    # And it still works afterwards.
    publish_until(ros_peer, lambda: pubs["skeleton"].publish(skeleton(clock.now().to_msg())),
                  lambda: arms, 15, "arms after bad input")


@pytest.mark.parametrize("params, fragment", [
    ({"camera.extrinsic": [0.0, 0.0, 1.0]}, "camera.extrinsic: expected 7 values"),
    ({"markers.dictionary": "DICT_4X4_51"}, "unknown ArUco dictionary"),
    ({"arms.min_confidence": 2.0}, "min_confidence must lie in [0, 1]"),
    ({"markers.error_correction_rate": 1.5}, "error_correction_rate must be in [0, 1]"),
    ({"markers.sharpen_amount": -1.0}, "sharpen_amount must be in [0, 10]"),
    ({"markers.prefilter_noise_target": -1.0}, "prefilter_noise_target must be finite"),
])
def test_bad_parameters_exit_with_a_clear_message(ros_graph, params, fragment):
    proc = ros_graph.start("hrc_perception", "perception_node", params=params)
    assert ros_graph.wait_any_exit(timeout=30.0) is proc
    assert proc.poll() == 2
    assert fragment in proc.log_text()
