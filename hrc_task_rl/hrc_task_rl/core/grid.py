"""The paper's 3×10×10 feature grid over the table workspace, and the action ↔ table mapping.

Grid convention: the workspace rectangle of :class:`~hrc_domain.scene.SceneConfig`
(``workspace_low`` .. ``workspace_high``) is cut into ``rows × cols`` equal cells; row ``i``
counts along +x (away from the robot, towards the human), column ``j`` along +y. A point on a
cell border belongs to the higher cell, except on the high edge of the workspace, which belongs
to the last cell.

Layers (the paper's F(1..3, i, j)):
    0: +1 in every cell holding the centre of at least one remaining block;
    1: -1 in the cells the LEFT arm occupies;
    2: -1 in the cells the RIGHT arm occupies.

Which cells an arm occupies (``arm_marking``):
    ``"footprint"`` (default): every cell whose rectangle intersects the arm's footprint on the
        table plane, i.e. the vertical projection of its forearm capsule and hand sphere (a 2-D
        stadium / disc of the primitive's radius). The forearm blocks grasps as much as the
        hand does, and the motion planner reacts to both, so the policy should see both.
    ``"hand"``: only the cell holding the hand-sphere centre (the paper's one-hot wording).
Arm parts outside the workspace mark nothing.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
from hrc_domain.scene import SceneConfig, default_cell
from hrc_domain.types import Block, CapsuleKind, HumanArmsState, Side

ARM_MARKINGS = ("footprint", "hand")
LAYER_BLOCKS, LAYER_LEFT_ARM, LAYER_RIGHT_ARM = 0, 1, 2


class WorkspaceGrid:
    """Cells over the workspace rectangle, and the observation encoder.

    Args:
        scene: provides the workspace rectangle (metres, robot base frame).
        rows, cols: cells along x and y (paper: 10 × 10).
        arm_marking: ``"footprint"`` or ``"hand"`` (see module docstring).
    """

    def __init__(self, scene: SceneConfig | None = None, rows: int = 10, cols: int = 10,
                 arm_marking: str = "footprint") -> None:
        if rows < 1 or cols < 1:
            raise ValueError(f"rows and cols must be >= 1, got {rows}×{cols}")
        if arm_marking not in ARM_MARKINGS:
            raise ValueError(f"arm_marking must be one of {ARM_MARKINGS}, got {arm_marking!r}")
        self.scene = scene or default_cell()
        self.rows, self.cols = int(rows), int(cols)
        self.arm_marking = arm_marking
        self.low = np.asarray(self.scene.workspace_low, dtype=np.float64)
        self.high = np.asarray(self.scene.workspace_high, dtype=np.float64)
        self.cell_size = (self.high - self.low) / np.array([self.rows, self.cols])
        # (rows*cols, 2) lower and upper corners of every cell, row-major.
        ii, jj = np.meshgrid(np.arange(self.rows), np.arange(self.cols), indexing="ij")
        index = np.stack([ii.ravel(), jj.ravel()], axis=1).astype(np.float64)
        self._cell_low = self.low + index * self.cell_size
        self._cell_high = self._cell_low + self.cell_size
        self._low, self._cell_size = self.low.tolist(), self.cell_size.tolist()

    @property
    def shape(self) -> tuple[int, int, int]:
        """Observation shape (3, rows, cols)."""
        return (3, self.rows, self.cols)

    def cell_of(self, xy) -> tuple[int, int] | None:
        """(row, col) of the cell holding table point ``xy`` (metres), None outside."""
        xy = np.asarray(xy, dtype=np.float64).reshape(2)
        if not self.scene.in_workspace(xy):
            return None
        # The tiny offset keeps decimal borders (0.34 = 0.30 + 1 cell) in the higher cell
        # despite binary rounding. (Plain floats: the same operations as numpy's, per axis.)
        (x, y), (x_low, y_low), (x_size, y_size) = xy.tolist(), self._low, self._cell_size
        return (min(math.floor((x - x_low) / x_size + 1e-9), self.rows - 1),
                min(math.floor((y - y_low) / y_size + 1e-9), self.cols - 1))

    def cell_centre(self, row: int, col: int) -> np.ndarray:
        """(2,) centre of cell (row, col), metres."""
        return self.low + (np.array([row, col], dtype=np.float64) + 0.5) * self.cell_size

    def encode(self, blocks: Iterable[Block], arms: HumanArmsState) -> np.ndarray:
        """The (3, rows, cols) float32 observation for remaining ``blocks`` and ``arms``."""
        grid = np.zeros(self.shape, dtype=np.float32)
        for block in blocks:
            cell = self.cell_of(block.position[:2])
            if cell is not None:
                grid[LAYER_BLOCKS, cell[0], cell[1]] = 1.0
        for side, layer in ((Side.LEFT, LAYER_LEFT_ARM), (Side.RIGHT, LAYER_RIGHT_ARM)):
            grid[layer][self.arm_cells(arms, side)] = -1.0
        return grid

    def arm_cells(self, arms: HumanArmsState, side: Side) -> np.ndarray:
        """(rows, cols) bool mask of the cells that arm ``side`` occupies."""
        mask = np.zeros(self.rows * self.cols, dtype=bool)
        for capsule in arms.capsules:
            if capsule.side != side:
                continue
            if self.arm_marking == "hand":
                if capsule.kind == CapsuleKind.SPHERE:
                    cell = self.cell_of(capsule.start[:2])
                    if cell is not None:
                        mask[cell[0] * self.cols + cell[1]] = True
                continue
            distance = segment_to_boxes_distance(capsule.start[:2], capsule.end[:2],
                                                 self._cell_low, self._cell_high)
            mask |= distance <= capsule.radius
        return mask.reshape(self.rows, self.cols)


class ActionMap:
    """Maps the policy's Box(2) action in [-1, 1]² onto the workspace rectangle and back.

    ``a = (-1, -1)`` is ``workspace_low``, ``(1, 1)`` is ``workspace_high``, linear between.
    Out-of-range or non-finite actions raise (the env clips the range first).
    """

    def __init__(self, scene: SceneConfig | None = None) -> None:
        self.scene = scene or default_cell()
        self.low = np.asarray(self.scene.workspace_low, dtype=np.float64)
        self.high = np.asarray(self.scene.workspace_high, dtype=np.float64)

    def to_xy(self, action) -> np.ndarray:
        """(2,) table point, metres, of an action in [-1, 1]²."""
        action = np.asarray(action, dtype=np.float64).reshape(2)
        if not np.all(np.isfinite(action)) or np.any(np.abs(action) > 1.0 + 1e-9):
            raise ValueError(f"action must be finite and in [-1, 1], got {action}")
        return self.low + (action + 1.0) * 0.5 * (self.high - self.low)

    def to_action(self, xy) -> np.ndarray:
        """(2,) float32 action in [-1, 1] for table point ``xy`` (clipped to the workspace)."""
        xy = np.clip(np.asarray(xy, dtype=np.float64).reshape(2), self.low, self.high)
        return (2.0 * (xy - self.low) / (self.high - self.low) - 1.0).astype(np.float32)


def segment_to_boxes_distance(p0, p1, box_low: np.ndarray, box_high: np.ndarray) -> np.ndarray:
    """Distance from the 2-D segment p0→p1 to each axis-aligned box.

    Args:
        p0, p1: (2,) segment end points.
        box_low, box_high: (N, 2) box corners.
    Returns:
        (N,) float64 distances, 0 where the segment touches or crosses a box.
    """
    p0 = np.asarray(p0, dtype=np.float64)
    p1 = np.asarray(p1, dtype=np.float64)
    # The segment intersects a box iff the parameter intervals of the two slabs overlap
    # (Liang–Barsky); otherwise the closest pair has an end point or a box corner in it.
    direction = p1 - p0
    t_enter = np.zeros(len(box_low))
    t_exit = np.ones(len(box_low))
    hits = np.ones(len(box_low), dtype=bool)
    for axis in range(2):
        if abs(direction[axis]) < 1e-12:
            hits &= (p0[axis] >= box_low[:, axis]) & (p0[axis] <= box_high[:, axis])
            continue
        t0 = (box_low[:, axis] - p0[axis]) / direction[axis]
        t1 = (box_high[:, axis] - p0[axis]) / direction[axis]
        t_enter = np.maximum(t_enter, np.minimum(t0, t1))
        t_exit = np.minimum(t_exit, np.maximum(t0, t1))
    hits &= t_enter <= t_exit

    def point_to_boxes(point: np.ndarray) -> np.ndarray:
        gap = np.maximum(np.maximum(box_low - point, point - box_high), 0.0)
        return np.hypot(gap[:, 0], gap[:, 1])

    distance = np.minimum(point_to_boxes(p0), point_to_boxes(p1))
    length_sq = float(direction @ direction)
    if length_sq > 1e-24:
        for corner in (box_low, box_high, np.stack([box_low[:, 0], box_high[:, 1]], axis=1),
                       np.stack([box_high[:, 0], box_low[:, 1]], axis=1)):
            t = np.clip((corner - p0) @ direction / length_sq, 0.0, 1.0)
            closest = p0 + t[:, None] * direction
            distance = np.minimum(distance, np.linalg.norm(corner - closest, axis=1))
    distance[hits] = 0.0
    return distance
