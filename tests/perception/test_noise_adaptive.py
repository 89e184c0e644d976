"""The frame's noise estimate and what it changes: a stronger pre-filter on noisy frames only;
clean, blurred and compressed frames are detected as before."""

from dataclasses import replace

import cv2
import numpy as np
import pytest
from hrc_perception.core.degrade import Condition, DefocusBlur, GaussianNoise, Jpeg, MotionBlur
from hrc_perception.core.markers import BlockLocator, MarkerConfig, noise_sigma
from perception_synthetic import default_camera, render

CONFIG = MarkerConfig(marker_length=0.0375)
# The same pre-filter on every frame, whatever its noise.
FIXED = replace(CONFIG, prefilter_noise_target=0.0)
CAMERA = default_camera()
BLOCKS = [(i, (0.35 + 0.1 * (i % 4), -0.2 + 0.13 * (i // 4), 0.025), 0.4 * i) for i in range(12)]


@pytest.fixture(scope="module")
def clean_image():
    return render(CAMERA, BLOCKS, marker_length=0.0375, noise_sigma=0.0)


def grey(image):
    return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)


@pytest.mark.parametrize("sigma", [2.0, 5.0, 10.0, 20.0])
def test_noise_estimate_matches_known_gaussian_noise(clean_image, sigma):
    """Gaussian noise of known sigma added to the grey render (markers, block edges and all)
    is estimated within 10 % (edges raise it a little) or the estimate's resolution, 0.25
    grey levels."""
    rng = np.random.default_rng(int(sigma))
    noisy = grey(clean_image) + rng.normal(0.0, sigma, clean_image.shape[:2])
    estimate = noise_sigma(np.clip(np.rint(noisy), 0, 255).astype(np.uint8))
    assert estimate == pytest.approx(sigma, rel=0.1, abs=0.25)


@pytest.mark.parametrize("condition", [
    Condition("clean"), Condition("motion 9", (MotionBlur(9, 30),)),
    Condition("defocus 5", (DefocusBlur(5),)), Condition("JPEG 10", (Jpeg(10),)),
], ids=lambda c: c.name)
def test_noiseless_frames_keep_the_fixed_prefilter_and_detections(clean_image, condition):
    image = condition.apply(clean_image, 0)
    locator = BlockLocator(CONFIG)
    noise = noise_sigma(grey(image))
    assert noise < 0.5
    assert locator.prefilter_sigma(noise) == CONFIG.prefilter_sigma
    ours, fixed = locator.detect(image, CAMERA), BlockLocator(FIXED).detect(image, CAMERA)
    assert [d.id for d in ours] == [d.id for d in fixed]
    for a, b in zip(ours, fixed):
        assert np.array_equal(a.corners, b.corners)


def test_prefilter_grows_with_noise_up_to_its_limit():
    locator = BlockLocator(CONFIG)
    sigmas = [locator.prefilter_sigma(n) for n in (0.0, 3.0, 8.0, 14.0, 30.0, 100.0)]
    assert sigmas[0] == sigmas[1] == CONFIG.prefilter_sigma  # little noise: the fixed one
    assert sigmas[1] < sigmas[2] < sigmas[3] == sigmas[4] == sigmas[5]
    assert sigmas[5] == CONFIG.prefilter_sigma_max
    # What is left of the noise: sigma / (2 sqrt(pi) s) = the target while s is free.
    assert 8.0 / (2 * np.sqrt(np.pi) * sigmas[2]) == pytest.approx(
        CONFIG.prefilter_noise_target)
    assert BlockLocator(FIXED).prefilter_sigma(30.0) == CONFIG.prefilter_sigma
    # A fixed pre-filter wider than the limit stays: noise never narrows it.
    wide = BlockLocator(replace(CONFIG, prefilter_sigma=2.0))
    assert wide.prefilter_sigma(0.0) == wide.prefilter_sigma(30.0) == 2.0


@pytest.mark.parametrize("condition", [
    Condition("noise 5", (GaussianNoise(5),)), Condition("noise 12", (GaussianNoise(12),)),
    Condition("noise 20", (GaussianNoise(20),)), Condition("noise 30", (GaussianNoise(30),)),
    Condition("motion 5 + noise 8", (MotionBlur(5, 45), GaussianNoise(8))),
    Condition("motion 7 + noise 5", (MotionBlur(7, 0), GaussianNoise(5))),
    Condition("motion 7 + noise 10", (MotionBlur(7, 60), GaussianNoise(10))),
], ids=lambda c: c.name)
def test_noisy_frames_lose_no_marker_and_give_no_wrong_pose(clean_image, condition):
    """On noisy frames every marker the fixed pre-filter locates is located, within 3 mm, and
    nothing else (these small markers, ~4 px cells, are the first a stronger filter loses)."""
    for seed in range(3):
        image = condition.apply(clean_image, seed)
        ours = {b.id: b for b in BlockLocator(CONFIG).process(image, CAMERA).blocks}
        fixed = {b.id for b in BlockLocator(FIXED).process(image, CAMERA).blocks}
        assert fixed <= set(ours), (condition.name, seed, fixed - set(ours))
        for block_id, block in ours.items():
            assert np.linalg.norm(block.position - np.asarray(BLOCKS[block_id][1])) < 0.003


@pytest.mark.parametrize("sigma", [0.0, 12.0])
def test_prefilter_equals_opencvs_default_gaussian(clean_image, sigma):
    """The pre-filter's shorter kernel (2.5 sigma) gives OpenCV's default (3 sigma) output."""
    image = Condition("", (GaussianNoise(sigma),) if sigma else ()).apply(clean_image, 0)
    locator = BlockLocator(CONFIG)
    frame = grey(image)
    wanted = locator.prefilter_sigma(noise_sigma(frame))
    assert (wanted > CONFIG.prefilter_sigma) == (sigma > 0)
    assert np.array_equal(locator.prefilter(frame), cv2.GaussianBlur(frame, (0, 0), wanted))
