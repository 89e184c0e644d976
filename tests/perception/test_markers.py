"""ArUco block localisation on synthetic renders (markers warped by their exact homography)."""

import numpy as np
import pytest
from hrc_perception.core.camera import CameraModel
from hrc_perception.core.markers import BlockLocator, MarkerConfig, aruco_dictionary
from perception_synthetic import K, default_camera, look_at, render

CONFIG = MarkerConfig(marker_length=0.0375)


def wrap(angle):
    return (angle + np.pi) % (2 * np.pi) - np.pi


def located(image, camera, config=CONFIG):
    result = BlockLocator(config).process(image, camera)
    return {b.id: b for b in result.blocks}, result


CAMERAS = {
    "overhead": default_camera(),
    "oblique": default_camera(eye=(0.95, 0.1, 0.75), target=(0.5, 0.0, 0.0), up=(0, 0, 1)),
}


@pytest.mark.parametrize("camera_name", sorted(CAMERAS))
def test_rotated_blocks_are_located_within_millimetres(camera_name):
    camera = CAMERAS[camera_name]
    blocks = [(0, (0.40, 0.10, 0.025), 0.0), (3, (0.55, -0.15, 0.025), 0.7),
              (7, (0.62, 0.22, 0.025), -2.0), (12, (0.34, -0.28, 0.025), 3.0),
              (49, (0.50, 0.00, 0.025), np.pi / 4)]
    found, result = located(render(camera, blocks, marker_length=0.0375), camera)
    assert not result.rejected and not result.duplicate_ids
    assert sorted(found) == [0, 3, 7, 12, 49]
    for block_id, centre, yaw in blocks:
        error = np.linalg.norm(found[block_id].position - centre)
        assert error < 0.003, f"block {block_id}: {error * 1000:.1f} mm"
        assert abs(wrap(found[block_id].yaw - yaw)) < np.deg2rad(4)
        assert found[block_id].tilt < np.deg2rad(15)


def test_table_frame_offset_is_applied():
    # Table top 0.1 m below the robot base: blocks centred at z = -0.075 in the robot frame.
    camera = default_camera()
    table = np.eye(4)
    table[2, 3] = -0.10
    config = MarkerConfig(marker_length=0.0375, robot_from_table=table)
    found, _ = located(render(camera, [(5, (0.5, 0.1, -0.075), 0.3)], marker_length=0.0375),
                       camera, config)
    assert np.linalg.norm(found[5].position - [0.5, 0.1, -0.075]) < 0.003


def test_without_snapping_pnp_alone_is_coarser_but_close():
    camera = default_camera()
    config = MarkerConfig(marker_length=0.0375, snap_to_table=False)
    found, _ = located(render(camera, [(2, (0.5, 0.05, 0.025), 0.2)], marker_length=0.0375),
                       camera, config)
    assert np.linalg.norm(found[2].position - [0.5, 0.05, 0.025]) < 0.05


def test_duplicate_ids_are_reported_and_not_used():
    camera = default_camera()
    blocks = [(4, (0.4, 0.1, 0.025), 0.0), (4, (0.6, -0.1, 0.025), 0.0),
              (9, (0.5, 0.2, 0.025), 0.0)]
    found, result = located(render(camera, blocks, marker_length=0.0375), camera)
    assert result.duplicate_ids == (4,)
    assert sorted(found) == [9]


def test_lifted_block_is_not_taken_for_one_on_the_table():
    camera = default_camera()
    blocks = [(1, (0.5, 0.0, 0.30), 0.0), (2, (0.4, 0.2, 0.025), 0.0)]
    found, result = located(render(camera, blocks, marker_length=0.0375), camera)
    assert sorted(found) == [2]
    assert result.rejected and result.rejected[0][0] == 1
    assert "block-top plane" in result.rejected[0][1]


def test_other_dictionary_is_not_detected():
    camera = default_camera()
    image = render(camera, [(3, (0.5, 0.0, 0.025), 0.0)], marker_length=0.0375)
    six_by_six = MarkerConfig(dictionary="DICT_6X6_50", marker_length=0.0375)
    assert BlockLocator(six_by_six).detect(image) == []
    assert [d.id for d in BlockLocator(CONFIG).detect(image)] == [3]


def test_empty_scene_gives_nothing():
    camera = default_camera()
    found, result = located(render(camera, []), camera)
    assert found == {} and result.rejected == () and result.duplicate_ids == ()


@pytest.mark.parametrize("kwargs", [
    {"dictionary": "DICT_9X9_1"}, {"marker_length": 0.06}, {"marker_length": -0.01},
    {"corner_refinement": "best"}, {"robot_from_table": np.eye(3)},
    {"sharpen_sigma": 0.0}, {"sharpen_sigma": np.nan}, {"sharpen_amount": -1.0},
    {"sharpen_amount": 11.0}, {"threshold_window_min": 2}, {"threshold_window_max": 7.5},
    {"threshold_window_min": 33, "threshold_window_max": 23},
    {"prefilter_noise_target": -1.0}, {"prefilter_noise_target": np.inf},
    {"prefilter_sigma_max": -0.5}, {"prefilter_sigma_max": 6.0},
    {"prefilter_sigma_max": np.nan},
])
def test_marker_config_validation(kwargs):
    with pytest.raises(ValueError):
        MarkerConfig(**kwargs)


def test_aruco_dictionary_by_name():
    assert aruco_dictionary("DICT_4X4_50").bytesList.shape[0] == 50
    with pytest.raises(ValueError, match="known"):
        aruco_dictionary("4X4")


@pytest.mark.parametrize("k, d, fragment", [
    (np.zeros(9), [], "uncalibrated"),
    (K.ravel(), [0.1, 0.2, 0.0], "coefficients"),
    (np.append(K.ravel()[:8], np.nan), [], "finite"),
])
def test_camera_model_rejects_invalid_camera_info(k, d, fragment):
    with pytest.raises(ValueError, match=fragment):
        CameraModel.from_camera_info(640, 480, k, d, np.eye(4))


def test_camera_model_rejects_unknown_distortion_model():
    with pytest.raises(ValueError, match="distortion model"):
        CameraModel.from_camera_info(640, 480, K.ravel(), [0] * 5, np.eye(4), "fisheye")


def test_projection_and_view_check():
    camera = CameraModel(640, 480, K, [], look_at((0.5, 0, 1.0), (0.5, 0, 0), (1, 0, 0)))
    pixels, depth = camera.project(np.array([[0.5, 0.0, 0.0], [0.5, 0.0, 2.0]]))
    assert np.allclose(pixels[0], [319.5, 239.5]) and depth[0] == pytest.approx(1.0)
    assert camera.in_view(np.array([[0.5, 0.0, 0.0], [0.5, 0.0, 2.0], [3.0, 0.0, 0.0]])).tolist() \
        == [True, False, False]
