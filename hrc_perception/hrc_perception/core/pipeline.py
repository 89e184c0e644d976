"""One camera frame through the block pipeline: detect, locate, filter, explain misses, track.

Used by the ROS node and the quality bench alike, so both measure the same code.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from hrc_domain.types import Capsule

from .camera import CameraModel
from .markers import BlockLocator, FrameResult, MarkerConfig
from .tasks import TaskList, TaskListConfig, TrackedBlock
from .visibility import miss_explainer


@dataclass(frozen=True)
class BlockFrame:
    """What one frame produced.

    Attributes:
        tracked: the whole task list after this frame (gone blocks included), by id.
        markers: the per-frame detections (accepted, duplicates, rejected).
        outside_region: ids of located blocks ignored for lying outside the accepted region.
    """

    tracked: tuple[TrackedBlock, ...]
    markers: FrameResult
    outside_region: tuple[int, ...] = ()


class BlockPerception:
    """Marker localisation plus the task list.

    Args:
        markers: detection and geometry.
        tasks: seen / hidden / gone rules.
        region: ((x_min, y_min), (x_max, y_max)) robot-frame rectangle, metres, where blocks
            count as tasks (markers elsewhere, e.g. blocks in the bin, are ignored); None: all.
        occlusion_margin: metres added to arm radii when explaining a missed marker.
    """

    def __init__(self, markers: MarkerConfig, tasks: TaskListConfig | None = None,
                 region: tuple[Sequence[float], Sequence[float]] | None = None,
                 occlusion_margin: float = 0.01) -> None:
        self.locator = BlockLocator(markers)
        self.task_list = TaskList(tasks)
        self.block_size = markers.block_size
        self.occlusion_margin = float(occlusion_margin)
        if region is not None:
            low, high = (np.asarray(corner, dtype=float).reshape(2) for corner in region)
            if not np.all(high > low):
                raise ValueError(f"region high corner {high} must exceed low corner {low}")
            region = (low, high)
        self.region = region

    def process(self, image: np.ndarray, camera: CameraModel, stamp: float,
                arms: Sequence[Capsule] | None = None) -> BlockFrame:
        """Process one image taken at ``stamp`` (seconds) with the arms seen at about that time.

        ``arms`` None means unknown: misses then cannot be explained by occlusion.
        """
        result = self.locator.process(image, camera)
        accepted, outside = [], []
        for block in result.blocks:
            if self.region is None or (np.all(block.position[:2] >= self.region[0])
                                       and np.all(block.position[:2] <= self.region[1])):
                accepted.append(block)
            else:
                outside.append(block.id)
        explain = miss_explainer(camera, arms or (), self.block_size, self.occlusion_margin)
        tracked = self.task_list.update(stamp, accepted, explain, result.duplicate_ids)
        return BlockFrame(tracked, result, tuple(outside))

    def reset(self) -> None:
        self.task_list.reset()
