"""Perception on degraded images (blur, JPEG, noise, low light): markers kept, no wrong pose."""

from dataclasses import replace

import cv2
import numpy as np
import pytest
from hrc_perception.core.degrade import (
    Condition,
    DefocusBlur,
    GaussianNoise,
    Jpeg,
    LowLight,
    MotionBlur,
)
from hrc_perception.core.markers import BlockLocator, MarkerConfig, MarkerDetection
from perception_synthetic import default_camera, render

CONFIG = MarkerConfig(marker_length=0.0375)
CAMERA = default_camera()
# A grid of blocks over the workspace, varied yaw: markers ~24 px wide from 0.95 m.
BLOCKS = [(i, (0.35 + 0.1 * (i % 4), -0.2 + 0.13 * (i // 4), 0.025), 0.4 * i) for i in range(12)]
CONDITIONS = [
    Condition("motion 5", (MotionBlur(5, 0),)),
    Condition("motion 5 diagonal", (MotionBlur(5, 45),)),
    Condition("defocus 5", (DefocusBlur(5),)),
    Condition("JPEG 15", (Jpeg(15),)),
    Condition("noise 12", (GaussianNoise(12),)),
    Condition("low light", (LowLight(0.2, photons=200),)),
    Condition("motion + noise + JPEG", (MotionBlur(5, 120), GaussianNoise(6), Jpeg(30))),
]
HEAVY = [
    Condition("motion 9", (MotionBlur(9, 30),)),
    Condition("defocus 7", (DefocusBlur(7),)),
    Condition("motion 9 + noise + JPEG", (MotionBlur(9, 100), GaussianNoise(10), Jpeg(20))),
    Condition("JPEG 5", (Jpeg(5),)),
    Condition("defocus 9", (DefocusBlur(9),)),
]


@pytest.fixture(scope="module")
def clean_image():
    return render(CAMERA, BLOCKS, marker_length=0.0375, noise_sigma=0.0)


def truth(block_id):
    return np.asarray(BLOCKS[block_id][1])


@pytest.mark.parametrize("condition", CONDITIONS, ids=lambda c: c.name)
def test_degradations_are_deterministic_per_seed(clean_image, condition):
    a, b = condition.apply(clean_image, 3), condition.apply(clean_image, 3)
    assert a.dtype == np.uint8 and a.shape == clean_image.shape
    assert np.array_equal(a, b)
    assert not np.array_equal(a, clean_image)
    if any(isinstance(s, (GaussianNoise, LowLight)) for s in condition.steps):
        assert not np.array_equal(a, condition.apply(clean_image, 4))


def test_blur_kernels_are_normalised_and_oriented():
    horizontal = MotionBlur(7, 0).kernel()
    assert horizontal.sum() == pytest.approx(1.0)
    assert np.count_nonzero(horizontal.sum(axis=0)) == 7  # spread over 7 columns
    assert np.count_nonzero(horizontal.sum(axis=1)) <= 2  # about one row
    assert np.allclose(MotionBlur(7, 90).kernel(), horizontal.T, atol=1e-6)
    disk = DefocusBlur(5).kernel()
    assert disk.sum() == pytest.approx(1.0)
    assert np.allclose(disk, disk.T, atol=2e-3)  # anti-aliased raster: nearly symmetric


@pytest.mark.parametrize("make", [lambda: MotionBlur(0.5), lambda: DefocusBlur(np.nan),
                                  lambda: Jpeg(0), lambda: GaussianNoise(-1),
                                  lambda: LowLight(1.5), lambda: LowLight(0.5, photons=0)])
def test_degradation_parameters_are_validated(make):
    with pytest.raises(ValueError):
        make()


def test_degradations_reject_non_uint8_images():
    with pytest.raises(ValueError, match="uint8"):
        Condition("x", (Jpeg(50),)).apply(np.zeros((4, 4), np.float32), 0)


@pytest.mark.parametrize("condition", CONDITIONS, ids=lambda c: c.name)
def test_every_marker_is_located_within_3_mm_and_no_false_pose(clean_image, condition):
    result = BlockLocator(CONFIG).process(condition.apply(clean_image, 0), CAMERA)
    found = {b.id: b for b in result.blocks}
    assert sorted(found) == [b[0] for b in BLOCKS], result.rejected
    for block_id, block in found.items():
        assert np.linalg.norm(block.position - truth(block_id)) < 0.003


@pytest.mark.parametrize("condition", HEAVY, ids=lambda c: c.name)
def test_heavy_degradation_loses_markers_but_never_gives_a_wrong_pose(clean_image, condition):
    located = 0
    for seed in range(3):
        result = BlockLocator(CONFIG).process(condition.apply(clean_image, seed), CAMERA)
        located += len(result.blocks)
        for block in result.blocks:
            assert 0 <= block.id < len(BLOCKS)
            assert np.linalg.norm(block.position - truth(block.id)) < 0.005
    assert located > 0  # the check above is not vacuous


def test_plane_square_rule_keeps_blurred_markers_pnp_checks_dropped(clean_image):
    """Under blur, solvePnP's tilt / depth of the same corners exceed the PnP limits (25 deg,
    6 cm) for some markers; the plane-projected square stays a square of the right size."""
    blurred = Condition("", (MotionBlur(7, 0),)).apply(clean_image, 0)
    snapped = BlockLocator(CONFIG)
    found = {b.id: b for b in snapped.process(blurred, CAMERA).blocks}
    assert len(found) == len(BLOCKS)
    pnp_rule = BlockLocator(MarkerConfig(marker_length=0.0375, snap_to_table=False))
    dropped = [d.id for d in snapped.detect(blurred)
               if isinstance(pnp_rule.locate(d, CAMERA), str)]
    assert dropped, "the PnP checks should drop some markers blurred by 7 px"
    for block_id in dropped:
        block = found[block_id]
        assert np.linalg.norm(block.position - truth(block_id)) < 0.003
        assert block.shape_error < CONFIG.max_shape_error
        assert block.height_error < CONFIG.max_height_error  # blur shrinks, never lifts


def detection_of(image, block_id, locator):
    return next(d for d in locator.detect(image) if d.id == block_id)


@pytest.mark.parametrize("shift", [(8.0, 0.0), (0.0, -10.0), (12.0, 12.0)])
def test_a_corrupted_corner_is_rejected(clean_image, shift):
    locator = BlockLocator(CONFIG)
    good = detection_of(clean_image, 5, locator)
    corners = good.corners.copy()
    corners[2] += shift
    reason = locator.locate(MarkerDetection(5, corners, good.contrast), CAMERA)
    assert isinstance(reason, str) and "square" in reason


def test_corners_of_a_lifted_or_sunken_marker_are_rejected(clean_image):
    """The same corners scaled about their centre: a bigger square is a marker above the plane
    (lifted), a much smaller one is not on the table either."""
    locator = BlockLocator(CONFIG)
    good = detection_of(clean_image, 6, locator)
    centre = good.corners.mean(axis=0)
    for scale, fragment in ((1.12, "off the block-top plane"), (0.8, "smaller than expected")):
        corners = centre + scale * (good.corners - centre)
        reason = locator.locate(MarkerDetection(6, corners, good.contrast), CAMERA)
        assert isinstance(reason, str) and fragment in reason
    assert not isinstance(locator.locate(good, CAMERA), str)


def test_a_tilted_marker_is_rejected():
    """Corners of a marker tilted 60 deg about its x axis, on a block top in view."""
    locator = BlockLocator(CONFIG)
    half, tilt = CONFIG.marker_length / 2, np.deg2rad(60)
    local = np.array([[-half, half], [half, half], [half, -half], [-half, -half]])
    points = np.column_stack([0.5 + local[:, 0], local[:, 1] * np.cos(tilt),
                              0.05 + local[:, 1] * np.sin(tilt)])
    pixels, _ = CAMERA.project(points)
    reason = locator.locate(MarkerDetection(3, pixels, 1.0), CAMERA)
    assert isinstance(reason, str) and "square" in reason


def test_a_square_without_a_white_quiet_zone_is_rejected(clean_image):
    """A marker-sized square on bare table: no white margin around a dark border."""
    locator = BlockLocator(CONFIG)
    grey = clean_image[..., 1]
    centre = np.array([60.0, 60.0])
    corners = centre + 12.0 * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
    detection = MarkerDetection(42, corners, *locator._verify_all(grey, [42], [corners])[0])
    reason = locator.locate(detection, CAMERA)
    assert isinstance(reason, str) and "quiet zone" in reason


@pytest.mark.parametrize("claimed", [9, 37])
def test_a_marker_read_as_another_id_is_rejected(clean_image, claimed):
    """Block 5's marker reported as id 9 (a block in view) or 37 (on no block): its bits fit
    its own code better than the claimed one, so the bit margin is zero."""
    locator = BlockLocator(CONFIG)
    grey = clean_image[..., 1]
    good = detection_of(clean_image, 5, locator)
    assert good.bit_margin > 3.0
    contrast, margin = locator._verify_all(grey, [claimed], [good.corners])[0]
    assert margin == 0.0
    reason = locator.locate(MarkerDetection(claimed, good.corners, contrast, margin), CAMERA)
    assert isinstance(reason, str) and "ambiguous" in reason


def test_a_clean_marker_has_full_contrast(clean_image):
    locator = BlockLocator(CONFIG)
    assert all(d.contrast > 0.8 for d in locator.detect(clean_image))


@pytest.mark.parametrize("seed", range(4))
def test_no_marker_appears_on_an_empty_degraded_scene(seed):
    image = render(CAMERA, [], arms=[((0.3, -0.3, 0.2), (0.6, 0.2, 0.25), 0.05)])
    for condition in CONDITIONS + HEAVY:
        assert BlockLocator(CONFIG).process(condition.apply(image, seed), CAMERA).blocks == ()


def yaw_error(a, b):
    return abs((a - b + np.pi) % (2 * np.pi) - np.pi)


def first_and_second_reading(image):
    """(FrameResult without the sharpened second reading, FrameResult with it)."""
    without = BlockLocator(replace(CONFIG, sharpen_amount=0.0)).process(image, CAMERA)
    return without, BlockLocator(CONFIG).process(image, CAMERA)


def test_heavy_defocus_markers_are_read_again_on_a_sharpened_crop(clean_image):
    """7 px defocus on ~24 px markers (cells ~4 px): the detector reads few of them; the
    sharpened second reading adds more, each at its true position and yaw."""
    without, with_second = first_and_second_reading(
        Condition("", (DefocusBlur(7),)).apply(clean_image, 0))
    first = {b.id for b in without.blocks}
    found = {b.id: b for b in with_second.blocks}
    assert first < set(found) and len(found) - len(first) >= 3, (first, sorted(found))
    for block_id, block in found.items():
        assert np.linalg.norm(block.position - truth(block_id)) < 0.003
        assert yaw_error(block.yaw, BLOCKS[block_id][2]) < np.deg2rad(3)
    assert with_second.duplicate_ids == ()


def test_a_marker_failing_verification_is_replaced_by_its_sharpened_reading(clean_image):
    """8 px defocus: markers the detector decodes but whose bits are ambiguous on the image are
    read again; the sharpened reading confirms them, and the ambiguous detection is dropped."""
    without, with_second = first_and_second_reading(
        Condition("", (DefocusBlur(8),)).apply(clean_image, 0))
    ambiguous = {i for i, reason in without.rejected if "ambiguous" in reason}
    recovered = ambiguous & {b.id for b in with_second.blocks}
    assert recovered, (without.rejected, with_second.blocks)
    assert not recovered & {i for i, _ in with_second.rejected}
    for block in with_second.blocks:
        assert np.linalg.norm(block.position - truth(block.id)) < 0.003


def test_the_sharpened_reading_keeps_to_marker_squares_and_new_ids(clean_image):
    """Candidates are read again only where their corners make a marker-sized square on the
    block-top plane, and never as an id found elsewhere (that would make both duplicates and
    drop the good one)."""
    image = Condition("", (DefocusBlur(7),)).apply(clean_image, 0)
    locator = BlockLocator(CONFIG)
    grey = locator.prefilter(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY))
    first = {d.id for d in locator.detect(image)}
    second = [d for d in locator.detect(image, CAMERA) if d.id not in first]
    assert second
    marker = second[0]
    corners = marker.corners
    [again] = locator._read_sharpened(grey, [corners], [], CAMERA)
    assert again.id == marker.id
    centre = corners.mean(axis=0)
    skewed = corners.copy()
    skewed[2] += (8.0, 0.0)
    for candidate in (skewed, centre + 0.8 * (corners - centre),
                      centre + 1.3 * (corners - centre)):
        assert locator._read_sharpened(grey, [candidate], [], CAMERA) == []
    elsewhere = MarkerDetection(marker.id, corners + (200.0, 0.0), 1.0, 5.0)
    assert locator._read_sharpened(grey, [corners], [elsewhere], CAMERA) == []
