"""Pluggable human motion models: where the two hands are on the table plane over time.

A model produces the (2, 2) array of hand-sphere centres ``[[left_x, left_y], [right_x, right_y]]``
(metres, world frame, at the scene's fixed arm height) and advances it in time. All randomness
comes from the ``np.random.Generator`` handed to ``reset``, so a seed fixes the whole motion.

Models (``make_human_model(name, ...)``):
  - ``gaussian`` (paper, section IV-A): each episode draws a mean from U(workspace); every
    ``resample_period`` seconds each hand draws a new target from N(mean, sigma^2 I), clipped
    to the workspace, and moves towards it in a straight line at up to ``speed`` m/s.
  - ``uniform``: the same, with targets drawn from U(workspace) (the robustness test).
  - ``static``: hands fixed at the given positions.
  - ``replay``: a recorded (times, positions) trajectory, linearly interpolated.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
from hrc_domain.scene import SceneConfig

HUMAN_MODELS: tuple[str, ...] = ("gaussian", "uniform", "static", "replay")

DEFAULT_SIGMA = 0.08  # metres
DEFAULT_RESAMPLE_PERIOD = 2.0  # seconds
DEFAULT_HUMAN_SPEED = 0.3  # m/s, an unhurried hand motion


class HumanMotionModel(ABC):
    """Interface: ``reset`` once per episode, then ``advance`` by the sim's time step."""

    @abstractmethod
    def reset(self, rng: np.random.Generator) -> np.ndarray:
        """Start an episode; returns the initial (2, 2) hand positions (left, right), metres."""

    @abstractmethod
    def advance(self, dt: float) -> np.ndarray:
        """Advance by ``dt`` seconds; returns the (2, 2) hand positions (left, right), metres."""


class TargetFollowingModel(HumanMotionModel):
    """Hands walk towards targets re-drawn every ``resample_period``, speed-bounded.

    Subclasses define ``_sample_targets`` (the distribution); this class owns the timing and the
    motion so every sampling model moves the same way.
    """

    def __init__(self, scene: SceneConfig, resample_period: float = DEFAULT_RESAMPLE_PERIOD,
                 speed: float = DEFAULT_HUMAN_SPEED) -> None:
        if not (np.isfinite(resample_period) and resample_period > 0):
            raise ValueError(f"resample_period must be finite and > 0 s, got {resample_period}")
        if not (np.isfinite(speed) and speed > 0):
            raise ValueError(f"human speed must be finite and > 0 m/s, got {speed}")
        self.scene = scene
        self.resample_period = float(resample_period)
        self.speed = float(speed)
        self._low = np.asarray(scene.workspace_low, dtype=float)
        self._high = np.asarray(scene.workspace_high, dtype=float)
        self._rng: np.random.Generator | None = None
        self._positions = np.zeros((2, 2))
        self._targets = np.zeros((2, 2))
        self._since_resample = 0.0

    @abstractmethod
    def _begin_episode(self, rng: np.random.Generator) -> None:
        """Draw the per-episode parameters (e.g. the gaussian mean)."""

    @abstractmethod
    def _sample_targets(self, rng: np.random.Generator) -> np.ndarray:
        """(2, 2) new hand targets inside the workspace."""

    def reset(self, rng: np.random.Generator) -> np.ndarray:
        self._rng = rng
        self._begin_episode(rng)
        self._positions = self._sample_targets(rng)
        self._targets = self._sample_targets(rng)
        self._since_resample = 0.0
        return self._positions.copy()

    def advance(self, dt: float) -> np.ndarray:
        if self._rng is None:
            raise RuntimeError("call reset(rng) before advance()")
        self._since_resample += dt
        # Integer count keeps resampling on a fixed grid independent of the step size.
        while self._since_resample >= self.resample_period - 1e-12:
            self._since_resample -= self.resample_period
            self._targets = self._sample_targets(self._rng)
        max_step = self.speed * dt
        # Per hand in plain floats (every control tick): the same operations as numpy's
        # norm of the offset, speed cap and step, so the same bits.
        moved = []
        for (target_x, target_y), (x, y) in zip(self._targets.tolist(),
                                                self._positions.tolist(), strict=True):
            offset_x, offset_y = target_x - x, target_y - y
            distance = math.sqrt(offset_x * offset_x + offset_y * offset_y)
            scale = max_step / max(distance, 1e-12) if distance > max_step else 1.0
            moved.append([x + offset_x * scale, y + offset_y * scale])
        self._positions = np.array(moved)
        return self._positions.copy()

    @property
    def targets(self) -> np.ndarray:
        """(2, 2) current hand targets, metres."""
        return self._targets.copy()


class GaussianModel(TargetFollowingModel):
    """Paper model: targets ~ N(mean, sigma^2 I) clipped to the workspace, mean ~ U(workspace)."""

    def __init__(self, scene: SceneConfig, sigma: float = DEFAULT_SIGMA, **kwargs) -> None:
        super().__init__(scene, **kwargs)
        if not (np.isfinite(sigma) and sigma > 0):
            raise ValueError(f"sigma must be finite and > 0 m, got {sigma}")
        self.sigma = float(sigma)
        self.mean = np.zeros(2)

    def _begin_episode(self, rng: np.random.Generator) -> None:
        self.mean = rng.uniform(self._low, self._high)

    def _sample_targets(self, rng: np.random.Generator) -> np.ndarray:
        samples = rng.normal(self.mean, self.sigma, size=(2, 2))
        return np.clip(samples, self._low, self._high)


class UniformModel(TargetFollowingModel):
    """Targets ~ U(workspace) for both hands."""

    def _begin_episode(self, rng: np.random.Generator) -> None:
        pass

    def _sample_targets(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(self._low, self._high, size=(2, 2))


class StaticModel(HumanMotionModel):
    """Hands fixed at ``positions`` ((2, 2) left, right; metres). Uses no randomness."""

    def __init__(self, positions) -> None:
        positions = np.asarray(positions, dtype=float)
        if positions.size != 4 or not np.all(np.isfinite(positions)):
            raise ValueError("static positions must be 4 finite numbers "
                             "[left_x, left_y, right_x, right_y]")
        self.positions = positions.reshape(2, 2)

    def reset(self, rng: np.random.Generator) -> np.ndarray:
        return self.positions.copy()

    def advance(self, dt: float) -> np.ndarray:
        return self.positions.copy()


class ReplayModel(HumanMotionModel):
    """A recorded trajectory: ``times`` (N,) seconds from episode start, ``positions`` (N, 2, 2).

    Linear interpolation; holds the first/last sample outside the recorded span.
    """

    def __init__(self, times, positions) -> None:
        times = np.asarray(times, dtype=float)
        positions = np.asarray(positions, dtype=float)
        if times.ndim != 1 or len(times) < 1 or positions.shape != (len(times), 2, 2):
            raise ValueError("replay needs times (N,) and positions (N, 2, 2)")
        if not (np.all(np.isfinite(times)) and np.all(np.isfinite(positions))):
            raise ValueError("replay times and positions must be finite")
        if np.any(np.diff(times) <= 0):
            raise ValueError("replay times must be strictly increasing")
        self.times = times
        self.flat = positions.reshape(len(times), 4)
        self._time = 0.0

    def _at(self, t: float) -> np.ndarray:
        values = [np.interp(t, self.times, self.flat[:, k]) for k in range(4)]
        return np.array(values).reshape(2, 2)

    def reset(self, rng: np.random.Generator) -> np.ndarray:
        self._time = 0.0
        return self._at(0.0)

    def advance(self, dt: float) -> np.ndarray:
        self._time += dt
        return self._at(self._time)


def make_human_model(name: str, scene: SceneConfig, sigma: float = DEFAULT_SIGMA,
                     resample_period: float = DEFAULT_RESAMPLE_PERIOD,
                     speed: float = DEFAULT_HUMAN_SPEED,
                     static_positions=None) -> HumanMotionModel:
    """Build a model by name (one of ``gaussian``, ``uniform``, ``static``).

    ``static`` without ``static_positions`` puts both hands outside the workspace on the human's
    side of the table (no obstruction). ``replay`` needs a ReplayModel built directly.
    """
    if name == "gaussian":
        return GaussianModel(scene, sigma=sigma, resample_period=resample_period, speed=speed)
    if name == "uniform":
        return UniformModel(scene, resample_period=resample_period, speed=speed)
    if name == "static":
        if static_positions is None or len(static_positions) == 0:
            x_far = scene.human_side_x - 0.05
            static_positions = [x_far, -0.2, x_far, 0.2]
        return StaticModel(static_positions)
    raise ValueError(f"unknown human model '{name}'; expected one of gaussian, uniform, static "
                     "(replay: construct ReplayModel)")
