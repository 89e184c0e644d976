"""Observation layers beyond the paper's 3×10×10 grid, stacked after it.

Every layer is a (rows, cols) float32 map over the grid cells of
:class:`~hrc_task_rl.core.grid.WorkspaceGrid` (same convention: row along +x, column along +y)
with values in [-1, 1], and is computed only from what the task planner receives on the real
robot — the task objects (perception: block poses) and the human arms' capsules with their
stamp (perception: ``/perception/human_arms``) — plus the env's own step counter. Nothing comes
from simulator truth, so the same layers run in-process and in the ROS env.

Layers (names for ``HrcEnv(observation=...)``):

- ``"verdict"`` — the goal check's verdict per block (what the logical baseline uses): +1 in a
  cell holding a remaining block whose grasp goal the env's goal check finds free now, -1 in a
  cell whose blocks all have an occupied goal, 0 where no block lies. Unitless.
- ``"history"`` — where the human has been working: a decayed footprint of both arms,
  ``h ← max(h · exp(-Δt / τ), f)`` with ``f`` the cells either arm's footprint covers now (1
  there, 0 elsewhere; the same cell test as layers 1/2), Δt the seconds between the arms'
  stamps of two updates and τ = ``history_tau`` seconds; the layer is ``-h`` (in [-1, 0]). It is
  updated once per env reset and once per step (the arms at each decision), so a cell the arm
  left Δt seconds ago reads ``-exp(-Δt / τ)``.
- ``"steps_left"`` — a constant map: the fraction of the episode's step budget still unused,
  ``(max_steps - steps taken) / max_steps`` in [0, 1] (near the end any free block is worth it).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np
from hrc_domain.types import Block, HumanArmsState, Side

from .grid import WorkspaceGrid
from .types import GoalCheck

OBSERVATION_LAYERS = ("verdict", "history", "steps_left")
DEFAULT_HISTORY_TAU = 10.0  # seconds: a few resampling periods of the human's targets


def validate_layers(layers: Iterable[str]) -> tuple[str, ...]:
    """The layer names as a tuple, each known and listed once (else ValueError)."""
    if isinstance(layers, str):
        layers = tuple(name for name in layers.split(",") if name)
    layers = tuple(layers)
    unknown = [name for name in layers if name not in OBSERVATION_LAYERS]
    if unknown:
        raise ValueError(f"unknown observation layers {unknown}; choose from "
                         f"{OBSERVATION_LAYERS}")
    if len(set(layers)) != len(layers):
        raise ValueError(f"observation layers listed twice: {layers}")
    return layers


class ExtraLayers:
    """Builds the extra layers of one env (state: the arm history).

    Args:
        grid: the paper's grid (cells, footprint test).
        layers: names from :data:`OBSERVATION_LAYERS`, in stacking order.
        goal_check: the env's goal check (``"verdict"``).
        max_steps: the episode's step budget (``"steps_left"``).
        history_tau: decay time constant of ``"history"``, seconds (> 0).
    """

    def __init__(self, grid: WorkspaceGrid, layers: Sequence[str], goal_check: GoalCheck,
                 max_steps: int, history_tau: float = DEFAULT_HISTORY_TAU) -> None:
        if not (math.isfinite(history_tau) and history_tau > 0):
            raise ValueError(f"history_tau must be finite and > 0 s, got {history_tau}")
        self.grid = grid
        self.layers = validate_layers(layers)
        self.goal_check = goal_check
        self.max_steps = int(max_steps)
        self.history_tau = float(history_tau)
        self._history = np.zeros((grid.rows, grid.cols), dtype=np.float64)
        self._history_stamp: float | None = None

    def __len__(self) -> int:
        return len(self.layers)

    def reset(self, arms: HumanArmsState) -> None:
        """Start an episode: the history holds only the arms now."""
        self._history[:] = 0.0
        self._history_stamp = None
        self.update(arms)

    def update(self, arms: HumanArmsState) -> None:
        """Fold the arms at one decision into the history."""
        if "history" not in self.layers:
            return
        footprint = (self.grid.arm_cells(arms, Side.LEFT)
                     | self.grid.arm_cells(arms, Side.RIGHT)).astype(np.float64)
        if self._history_stamp is not None:
            elapsed = max(0.0, float(arms.stamp) - self._history_stamp)
            self._history *= math.exp(-elapsed / self.history_tau)
        self._history = np.maximum(self._history, footprint)
        self._history_stamp = float(arms.stamp)

    def encode(self, blocks: Sequence[Block], arms: HumanArmsState,
               steps_taken: int) -> np.ndarray:
        """(len(layers), rows, cols) float32 layers for the scene now."""
        out = np.zeros((len(self.layers), self.grid.rows, self.grid.cols), dtype=np.float32)
        for index, name in enumerate(self.layers):
            if name == "verdict":
                out[index] = self._verdict(blocks, arms)
            elif name == "history":
                out[index] = -self._history
            else:
                left = max(0, self.max_steps - int(steps_taken)) / self.max_steps
                out[index] = left
        return out

    def _verdict(self, blocks: Sequence[Block], arms: HumanArmsState) -> np.ndarray:
        layer = np.zeros((self.grid.rows, self.grid.cols), dtype=np.float32)
        for block in blocks:
            cell = self.grid.cell_of(block.position[:2])
            if cell is None:
                continue
            if not self.goal_check(block, arms):
                layer[cell] = 1.0  # a free block in the cell wins over an occupied one
            elif layer[cell] == 0.0:
                layer[cell] = -1.0
        return layer
