"""Message <-> core conversions with hand-built messages; parameter file vs node defaults."""

from pathlib import Path

import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from hrc_domain.scene import CELLS_DIR, default_cell, load_cell
from hrc_domain.types import Capsule, CapsuleKind, HumanArmsState, Side
from hrc_perception.core.tasks import TrackedBlock, TrackStatus
from hrc_perception.ros import conversions
from hrc_perception.ros.perception_node import PARAMETERS, cell_parameters
from sensor_msgs.msg import CameraInfo, Image

from hrc_interfaces.msg import HumanArms, Skeleton

PACKAGE = Path(__file__).resolve().parents[2] / "hrc_perception"


def image(encoding, pixels: np.ndarray, pad=0) -> Image:
    height, width = pixels.shape[:2]
    channels = 1 if pixels.ndim == 2 else pixels.shape[2]
    step = width * channels + pad
    rows = np.zeros((height, step), np.uint8)
    rows[:, :width * channels] = pixels.reshape(height, -1)
    return Image(height=height, width=width, encoding=encoding, step=step,
                 data=rows.tobytes())


def test_rgb_bgr_and_mono_images_convert_to_opencv_order():
    rgb = np.zeros((2, 3, 3), np.uint8)
    rgb[..., 0] = 200  # red
    assert conversions.image_from_msg(image("rgb8", rgb))[0, 0].tolist() == [0, 0, 200]
    assert conversions.image_from_msg(image("bgr8", rgb))[0, 0].tolist() == [200, 0, 0]
    rgba = np.dstack([rgb, np.full((2, 3), 255, np.uint8)])
    assert conversions.image_from_msg(image("rgba8", rgba, pad=4))[1, 2].tolist() == [0, 0, 200]
    mono = np.arange(6, dtype=np.uint8).reshape(2, 3)
    assert np.array_equal(conversions.image_from_msg(image("mono8", mono, pad=2)), mono)


@pytest.mark.parametrize("msg, fragment", [
    (Image(height=0, width=0, encoding="bgr8"), "empty"),
    (Image(height=2, width=2, encoding="32FC1", step=8, data=bytes(16)), "encoding"),
    (Image(height=2, width=2, encoding="bgr8", step=6, data=bytes(5)), "size"),
    (Image(height=2, width=2, encoding="bgr8", step=4, data=bytes(8)), "size"),
])
def test_bad_images_raise(msg, fragment):
    with pytest.raises(ValueError, match=fragment):
        conversions.image_from_msg(msg)


def test_camera_info_conversion_and_rejection():
    info = CameraInfo(width=640, height=480, distortion_model="plumb_bob",
                      k=[600.0, 0, 320, 0, 600, 240, 0, 0, 1], d=[0.0] * 5)
    camera = conversions.camera_from_info(info, np.eye(4))
    assert camera.camera_matrix[0, 0] == 600 and camera.distortion.size == 5
    with pytest.raises(ValueError, match="uncalibrated"):
        conversions.camera_from_info(CameraInfo(width=640, height=480), np.eye(4))


def test_skeleton_conversion():
    msg = Skeleton(layout="ZED_BODY_18",
                   keypoints=[Point(x=float(i), y=0.0, z=1.0) for i in range(18)],
                   confidences=[0.5] * 18)
    msg.header.stamp = Time(sec=3, nanosec=500_000_000)
    observation = conversions.skeleton_from_msg(msg)
    assert observation.stamp == 3.5 and observation.keypoints.shape == (18, 3)
    assert observation.keypoints[4].tolist() == [4.0, 0.0, 1.0]
    msg.confidences = [0.5] * 17
    with pytest.raises(ValueError, match="confidences"):
        conversions.skeleton_from_msg(msg)


def test_arms_and_tasks_messages():
    state = HumanArmsState(12.25, (
        Capsule(Side.RIGHT, CapsuleKind.CYLINDER, (1, 0, 0.1), (0.7, 0, 0.1), 0.045),
        Capsule(Side.RIGHT, CapsuleKind.SPHERE, (0.62, 0, 0.1), (0.62, 0, 0.1), 0.06)))
    msg = conversions.human_arms_msg(state, "world")
    assert msg.source == HumanArms.SOURCE_PERCEPTION and msg.header.frame_id == "world"
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 250_000_000)
    assert [(c.side, c.kind) for c in msg.capsules] == [(1, 0), (1, 1)]
    assert msg.capsules[0].end.x == pytest.approx(0.7) and msg.capsules[1].radius == 0.06
    block = TrackedBlock(7, np.array([0.5, 0.1, 0.025]), np.pi / 2, TrackStatus.HIDDEN, 1.0)
    tasks = conversions.task_objects_msg([block], Time(sec=1), "world")
    obj = tasks.objects[0]
    assert obj.id == 7 and obj.state == 0 and obj.pose.position.y == pytest.approx(0.1)
    assert obj.pose.orientation.z == pytest.approx(np.sqrt(0.5))


def test_parameter_file_mirrors_node_defaults():
    params = yaml.safe_load((PACKAGE / "config" / "perception.yaml").read_text())
    tree = params["perception_node"]["ros__parameters"]

    def flatten(node, prefix=""):
        for key, value in node.items():
            if isinstance(value, dict):
                yield from flatten(value, f"{prefix}{key}.")
            else:
                yield f"{prefix}{key}", value

    assert dict(flatten(tree)) == PARAMETERS
    assert not set(cell_parameters(default_cell())) & set(PARAMETERS)  # they follow the cell


@pytest.mark.parametrize("cell_name", ["panda_table.yaml", "narrow_table.yaml"])
def test_default_extrinsic_and_task_region_follow_the_cell(cell_name):
    from hrc_perception.core.frames import parse_transform
    from hrc_sim.core.camera import CameraConfig

    cell = load_cell(CELLS_DIR / cell_name)
    derived = cell_parameters(cell)
    np.testing.assert_allclose(parse_transform(derived["camera.extrinsic"], "camera.extrinsic"),
                               CameraConfig.overhead(cell).world_from_camera(), atol=1e-12)
    np.testing.assert_allclose(derived["tasks.region_low"], np.array(cell.workspace_low) - 0.05)
    np.testing.assert_allclose(derived["tasks.region_high"],
                               np.array(cell.workspace_high) + 0.05)
