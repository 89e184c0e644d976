"""Seeded block layouts: non-overlapping positions in the workspace rectangle."""

from __future__ import annotations

import numpy as np
from hrc_domain.scene import SceneConfig

MAX_YAW = np.pi / 4  # radians; a cube is symmetric beyond +-45 degrees


def scatter_blocks(rng: np.random.Generator, scene: SceneConfig, count: int,
                   clearance: float = 0.02, max_attempts: int = 20000
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Draw ``count`` block centres (count, 2) and yaws (count,) without overlap.

    Centres keep ``block_size * sqrt(2) + clearance`` apart (no overlap whatever the yaws) and
    half a block (rotated) inside the workspace. Raises ValueError when they do not fit.
    """
    if count < 0:
        raise ValueError(f"block count must be >= 0, got {count}")
    reach = scene.block_size * np.sqrt(2) / 2
    low = np.asarray(scene.workspace_low) + reach
    high = np.asarray(scene.workspace_high) - reach
    separation = 2 * reach + clearance
    centres: list[np.ndarray] = []
    for _ in range(max_attempts):
        if len(centres) == count:
            break
        candidate = rng.uniform(low, high)
        if all(np.linalg.norm(candidate - c) >= separation for c in centres):
            centres.append(candidate)
    if len(centres) < count:
        raise ValueError(f"could not place {count} blocks without overlap in the workspace")
    yaws = rng.uniform(-MAX_YAW, MAX_YAW, size=count)
    return np.array(centres).reshape(count, 2), yaws
