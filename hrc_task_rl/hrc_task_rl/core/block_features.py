"""Per-block features for a learned task planner, from what the real robot perceives.

Each remaining block at a decision gets a row of :data:`FEATURE_NAMES`, computed only from the
task objects (block poses), the human arms' capsules with their stamp (perception) and the
env's step counter — nothing from simulator truth, so the same rows come from the in-process
twin and from the ROS topics. Distances are metres in the table plane, clipped at
:data:`FAR` (an absent hand counts as far).

Features:

- ``hand_now`` / ``forearm_now``: distance from the block's centre to the nearest hand centre /
  forearm axis (either side) now;
- ``hand_memory``: distance to the nearest hand position remembered over the last decisions,
  each memory weighted by its age: ``min_k (d_k + FAR · (1 − exp(−age_k / τ)))`` — a hand that
  was on the block a moment ago reads near 0, one there a minute ago reads near FAR;
- ``hand_mean``: distance to the decayed mean of both hands' positions over the episode (where
  the human works: the gaussian model's mean, the real person's station), weight
  ``exp(−age / τ)``;
- ``reach``: distance from the robot base (the origin) to the block — a longer move;
- ``to_bin``: distance from the block to the bin's centre — a longer transfer;
- ``steps_left``: fraction of the step budget still unused.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from hrc_domain.geometry import segment_distance_one
from hrc_domain.scene import SceneConfig
from hrc_domain.types import Block, CapsuleKind, HumanArmsState

FEATURE_NAMES = ("hand_now", "forearm_now", "hand_memory", "hand_mean", "reach", "to_bin",
                 "steps_left")
FAR = 1.0  # metres: beyond the table's reach, "no hand near"
DEFAULT_MEMORY_TAU = 10.0  # seconds: a few resampling periods of the human's targets


class BlockFeatures:
    """Feature rows of the remaining blocks, with the episode's memory of the hands.

    Args:
        scene: the cell (the bin's centre).
        max_steps: the episode's step budget (``steps_left``).
        memory_tau: the decay time constant of the hand memory, seconds (> 0).
    """

    def __init__(self, scene: SceneConfig, max_steps: int,
                 memory_tau: float = DEFAULT_MEMORY_TAU) -> None:
        if not (math.isfinite(memory_tau) and memory_tau > 0):
            raise ValueError(f"memory_tau must be finite and > 0 s, got {memory_tau}")
        if max_steps < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps}")
        self.bin_xy = np.asarray(scene.bin_center, dtype=np.float64)
        self.max_steps = int(max_steps)
        self.memory_tau = float(memory_tau)
        self._memory: list[tuple[float, np.ndarray]] = []  # (stamp, (k, 2) hand centres)

    def reset(self) -> None:
        """Start an episode: no memory."""
        self._memory.clear()

    def observe(self, arms: HumanArmsState) -> None:
        """Remember the hands at one decision (call once per decision, before ``rows``)."""
        hands = _hand_centres(arms)
        if self._memory and float(arms.stamp) <= self._memory[-1][0]:
            self._memory[-1] = (float(arms.stamp), hands)  # the same instant seen again
        else:
            self._memory.append((float(arms.stamp), hands))

    def rows(self, blocks: Sequence[Block], arms: HumanArmsState,
             steps_taken: int) -> np.ndarray:
        """(len(blocks), len(FEATURE_NAMES)) float64 feature rows, in ``blocks`` order."""
        xy = block_xy(blocks)
        out = np.empty((len(xy), len(FEATURE_NAMES)))
        out[:, :2] = arm_distances(xy, arms)
        now = float(arms.stamp)
        memory, weights, mean_sum = np.full(len(xy), FAR), 0.0, np.zeros(2)
        for stamp, seen in self._memory:
            if not len(seen):
                continue
            decay = math.exp(-max(0.0, now - stamp) / self.memory_tau)
            nearest = np.linalg.norm(xy[:, None, :] - seen[None, :, :], axis=2).min(axis=1)
            memory = np.minimum(memory, nearest + FAR * (1.0 - decay))
            weights += decay * len(seen)
            mean_sum += decay * seen.sum(axis=0)
        out[:, 2] = np.minimum(memory, FAR)
        out[:, 3] = (np.minimum(np.linalg.norm(xy - mean_sum / weights, axis=1), FAR)
                     if weights > 0 else FAR)
        out[:, 4] = np.linalg.norm(xy, axis=1)
        out[:, 5] = np.linalg.norm(xy - self.bin_xy, axis=1)
        out[:, 6] = max(0, self.max_steps - int(steps_taken)) / self.max_steps
        return out


def block_xy(blocks: Sequence[Block]) -> np.ndarray:
    """(n, 2) table-plane centres of ``blocks``."""
    return np.array([b.position[:2] for b in blocks], dtype=np.float64).reshape(-1, 2)


def arm_distances(xy: np.ndarray, arms: HumanArmsState) -> np.ndarray:
    """(n, 2) table-plane distances from each point of ``xy`` (n, 2) to the nearest hand centre
    and to the nearest forearm axis of ``arms``, metres, clipped at :data:`FAR`."""
    hands = _hand_centres(arms)
    forearms = [(np.append(c.start[:2], 0.0), np.append(c.end[:2], 0.0))
                for c in arms.capsules if c.kind == CapsuleKind.CYLINDER]
    out = np.full((len(xy), 2), FAR)
    for i, point in enumerate(xy):
        out[i, 0] = min([FAR] + [float(np.linalg.norm(point - h)) for h in hands])
        flat = np.append(point, 0.0)  # the point as a zero-length segment in the plane
        out[i, 1] = min([FAR] + [segment_distance_one(flat, flat, start, end)
                                 for start, end in forearms])
    return out


def _hand_centres(arms: HumanArmsState) -> np.ndarray:
    """(k, 2) table-plane centres of the hand spheres in ``arms`` (k = 0 without hands)."""
    return np.array([c.start[:2] for c in arms.capsules if c.kind == CapsuleKind.SPHERE],
                    dtype=np.float64).reshape(-1, 2)
