"""Image degradations of real cameras: motion and defocus blur, JPEG, sensor noise, low light.

Each degradation is a frozen dataclass with ``apply(image, rng) -> image`` on (H, W) or (H, W, 3)
uint8 images; a :class:`Condition` chains several and derives its random generator from a seed,
so the same seed always gives the same image. Used to measure and test perception on frames like
those of a ZED or RGB camera over a table (blurred by motion or focus, compressed for transport,
noisy, dark).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


def _check_image(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image)
    if image.dtype != np.uint8 or image.ndim not in (2, 3) or (
            image.ndim == 3 and image.shape[2] != 3):
        raise ValueError(f"expected an (H, W) or (H, W, 3) uint8 image, got {image.dtype} "
                         f"{image.shape}")
    return image


# Blur kernels are drawn anti-aliased at this supersampling and area-averaged down.
_SUPERSAMPLE = 16


def _area_kernel(canvas: np.ndarray, size: int) -> np.ndarray:
    """The (size, size) normalised float32 kernel of a supersampled drawing."""
    kernel = cv2.resize(canvas, (size, size), interpolation=cv2.INTER_AREA)
    return kernel / kernel.sum()


def _filtered(image: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    return cv2.filter2D(_check_image(image), -1, kernel, borderType=cv2.BORDER_REPLICATE)


@dataclass(frozen=True)
class MotionBlur:
    """Linear motion blur: the image smeared along a segment of ``length`` pixels.

    Attributes:
        length: pixels (>= 1; 1 leaves the image unchanged).
        angle_deg: direction of motion in the image, degrees from +u towards +v.
    """

    length: float
    angle_deg: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.length) and self.length >= 1.0):
            raise ValueError(f"motion blur length must be >= 1 px, got {self.length}")
        if not np.isfinite(self.angle_deg):
            raise ValueError("motion blur angle must be finite")

    def kernel(self) -> np.ndarray:
        """Normalised float32 kernel: an anti-aliased line drawn at 16x, area-averaged down."""
        size = int(np.ceil(self.length)) | 1  # odd, so the blur is centred
        scale = _SUPERSAMPLE
        canvas = np.zeros((size * scale, size * scale), np.float32)
        centre = (size * scale - 1) / 2.0
        half = (self.length - 1.0) / 2.0 * scale
        direction = np.array([np.cos(np.deg2rad(self.angle_deg)),
                              np.sin(np.deg2rad(self.angle_deg))])
        start, end = centre - half * direction, centre + half * direction
        cv2.line(canvas, tuple(int(round(c * 16)) for c in start),
                 tuple(int(round(c * 16)) for c in end), 1.0, scale, cv2.LINE_AA, 4)
        return _area_kernel(canvas, size)

    def apply(self, image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return _filtered(image, self.kernel())


@dataclass(frozen=True)
class DefocusBlur:
    """Defocus blur: a uniform disk (the lens' circle of confusion) of ``diameter`` pixels."""

    diameter: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.diameter) and self.diameter >= 1.0):
            raise ValueError(f"defocus diameter must be >= 1 px, got {self.diameter}")

    def kernel(self) -> np.ndarray:
        size = int(np.ceil(self.diameter)) | 1
        scale = _SUPERSAMPLE
        canvas = np.zeros((size * scale, size * scale), np.float32)
        centre = int(round((size * scale - 1) / 2.0 * 16))
        cv2.circle(canvas, (centre, centre), int(round(self.diameter * scale / 2.0 * 16)), 1.0,
                   -1, cv2.LINE_AA, 4)
        return _area_kernel(canvas, size)

    def apply(self, image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        return _filtered(image, self.kernel())


@dataclass(frozen=True)
class Jpeg:
    """JPEG compression round trip at ``quality`` (1..100, OpenCV's scale)."""

    quality: int

    def __post_init__(self) -> None:
        if not 1 <= int(self.quality) <= 100:
            raise ValueError(f"JPEG quality must be in 1..100, got {self.quality}")

    def apply(self, image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        image = _check_image(image)
        ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(self.quality)])
        if not ok:
            raise RuntimeError("JPEG encoding failed")
        return cv2.imdecode(data, cv2.IMREAD_UNCHANGED)


@dataclass(frozen=True)
class GaussianNoise:
    """Additive white Gaussian sensor noise, ``sigma`` grey levels, independent per channel."""

    sigma: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.sigma) and self.sigma >= 0):
            raise ValueError(f"noise sigma must be finite and >= 0, got {self.sigma}")

    def apply(self, image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        image = _check_image(image)
        noisy = image + rng.normal(0.0, self.sigma, image.shape)
        return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)


@dataclass(frozen=True)
class LowLight:
    """Under-exposure: intensities scaled by ``gain`` (< 1) with photon shot noise.

    ``photons`` is the mean photon count a full-white pixel collects at this exposure; each
    pixel's count is Poisson, so dark frames get the grainy, signal-dependent noise of a real
    sensor. The result is not gained back up (no auto-exposure), so contrast drops to ``gain``.
    """

    gain: float
    photons: float = 400.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.gain) and 0 < self.gain <= 1):
            raise ValueError(f"low-light gain must be in (0, 1], got {self.gain}")
        if not (np.isfinite(self.photons) and self.photons > 0):
            raise ValueError(f"photons must be finite and > 0, got {self.photons}")

    def apply(self, image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        image = _check_image(image)
        expected = image.astype(np.float64) / 255.0 * self.photons
        counts = rng.poisson(expected)
        dark = counts / self.photons * 255.0 * self.gain
        return np.clip(np.rint(dark), 0, 255).astype(np.uint8)


Degradation = MotionBlur | DefocusBlur | Jpeg | GaussianNoise | LowLight


@dataclass(frozen=True)
class Condition:
    """A named chain of degradations applied in order (e.g. blur, then noise, then JPEG)."""

    name: str
    steps: tuple[Degradation, ...] = ()

    def apply(self, image: np.ndarray, seed: int) -> np.ndarray:
        """The degraded image; the same (image, seed) always gives the same result."""
        rng = np.random.default_rng(seed)
        image = _check_image(image)
        for step in self.steps:
            image = step.apply(image, rng)
        return image
