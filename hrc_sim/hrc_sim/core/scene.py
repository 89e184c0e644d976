"""Geometry of the HRC table scene (paper section IV-A, Fig. 4), shared by every package.

The Panda base is at the origin on the table top (z = 0 is the table surface). The human
stands across the table at +x and reaches over it; the bin is beside the robot at -y.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SceneConfig:
    """Dimensions of the scene, metres.

    Attributes:
        workspace_low, workspace_high: (x, y) corners of the table region where blocks lie and
            the human's hands move; the 10×10 observation grid covers exactly this rectangle.
        table_center, table_size: the table box (its top face is at z = 0).
        bin_center: (x, y) of the bin's floor centre; bin_size: (x, y, wall height).
        block_size: edge of the cube blocks.
        arm_height: z of the human forearm axis and hand centre (the paper's fixed height).
        forearm_length, forearm_radius, hand_radius: the cylinder–sphere arm model.
        human_side_x: x of the table edge the arms enter from.
    """

    workspace_low: tuple[float, float] = (0.30, -0.35)
    workspace_high: tuple[float, float] = (0.70, 0.35)
    table_center: tuple[float, float, float] = (0.45, 0.0, -0.02)
    table_size: tuple[float, float, float] = (1.3, 1.4, 0.04)
    bin_center: tuple[float, float] = (0.0, -0.55)
    bin_size: tuple[float, float, float] = (0.30, 0.25, 0.12)
    block_size: float = 0.05
    arm_height: float = 0.10
    forearm_length: float = 0.28
    forearm_radius: float = 0.045
    hand_radius: float = 0.06
    human_side_x: float = 1.05

    def __post_init__(self) -> None:
        low, high = np.asarray(self.workspace_low), np.asarray(self.workspace_high)
        if not np.all(high > low):
            raise ValueError(f"workspace_high {self.workspace_high} must exceed workspace_low")
        for name in ("block_size", "forearm_length", "forearm_radius", "hand_radius"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0")

    def in_workspace(self, xy) -> bool:
        """True when the (2,) point lies inside the workspace rectangle (bounds included)."""
        xy = np.asarray(xy, dtype=float)
        return bool(
            np.all(np.isfinite(xy))
            and np.all(xy >= self.workspace_low)
            and np.all(xy <= self.workspace_high)
        )
