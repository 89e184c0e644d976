"""``contested*``: take the blocks where the human works while they are free, keep the rest.

Why: with the human's arms working around one area, the failures of logical picking come
from the end of an episode — the blocks left are the ones the arms cover for the rest of the
step budget (docs/results/planner/README.md: choosing the safest block now halves replans
and does not reduce failures; the forecast oracle's "most contested first" does). These
strategies make that whole-episode choice without a forecast, from what the robot perceives:
the task objects (block poses), the human arms' capsules with their stamp, and the goal check
(the same inputs as ``logical`` and ``learned``; nothing from simulator truth).

Rule, per decision:

1. remember the arms seen (:class:`~hrc_task_rl.core.block_features.BlockFeatures` for the
   hands; the whole arm states for ``occupancy``);
2. candidates = the blocks the goal check finds free now
   (:func:`~hrc_task_rl.core.strategies.free_blocks`); of those, the *clear* ones: no hand
   centre nor forearm axis nearer than ``clearance`` to the block's centre now (near an arm
   the executor stands and slows, so a task started there tends to fail midway); all
   candidates when none is clear;
3. a block chosen at the previous decision and still on the table (its task failed) is
   passed over while another candidate is left, so a rule this deterministic does not spend
   the budget on one block;
4. the most contested candidate by ``score`` (ties: by ``tie_break``, then lowest id):

   - ``hand_mean``: nearest to the decayed mean of the hands over the episode (where the
     human works);
   - ``hand_memory``: nearest to a remembered hand position, older memories counting as
     farther (:mod:`~hrc_task_rl.core.block_features`);
   - ``occupancy``: the largest decayed fraction of the remembered arm states whose goal
     check finds the block occupied (weight ``exp(−age / occupancy_tau)``);
   - ``arm_distance``: the smallest decayed mean, over the remembered arm states (same
     weights), of the table-plane distance to the nearest hand centre or forearm axis — the
     forearms cover the table between the hands and the person, where the hands' mean does
     not look;

   With ``need_aware``: when the remaining uncontested blocks — found occupied in at most
   ``uncontested_below`` (decayed fraction) of the remembered arm states, or, with
   ``uncontested_beyond`` set, at least that far from the arms on decayed mean
   (``arm_distance``) — are at least the blocks still to pick, the *least* contested
   candidate instead: the uncontested blocks alone finish the episode, so no contested block
   is risked (a task started beside the human's working area tends to be cut off by an
   arm); the most contested only while the uncontested ones would not suffice;
5. no block free: the lowest-id block. The env finds its goal occupied and holds
   ``occupied_hold`` without moving, whichever block was named (its goal check is this one,
   on the same arms), so the choice changes nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from hrc_domain.types import HumanArmsState

from .block_features import FEATURE_NAMES, BlockFeatures, arm_distances, block_xy
from .grid import ActionMap
from .strategies import free_blocks
from .types import GoalCheck

SCORES = ("hand_mean", "hand_memory", "occupancy", "arm_distance")
_COLUMN = {name: FEATURE_NAMES.index(name) for name in FEATURE_NAMES}


@dataclass(frozen=True)
class ContestedParams:
    """Parameters of a contested-first strategy.

    Attributes:
        score: how contested a block is (:data:`SCORES`).
        tie_break: the score that orders ties of ``score`` (:data:`SCORES`).
        clearance: metres; a free block with a hand centre or forearm axis nearer than this
            now is taken only when no free block is clear (0: no bar).
        memory_tau: seconds; decay of the hand memory and of the hands' mean.
        occupancy_tau: seconds; decay of the remembered arm states (``occupancy``,
            ``arm_distance``, ``need_aware``).
        need_aware: least contested first while the uncontested blocks suffice (module doc).
        uncontested_below: decayed occupancy fraction in [0, 1] up to which a block counts as
            uncontested (``need_aware``).
        uncontested_beyond: metres, or None; when set, a block counts as uncontested from
            this decayed mean arm distance on instead (``need_aware``; smooth in space, so
            it reads the working area from the first decisions, where a few occupancy
            samples say "free" for every block the arms were not on at those instants).
    """

    score: str = "hand_mean"
    tie_break: str = "hand_mean"
    clearance: float = 0.10
    memory_tau: float = 30.0
    occupancy_tau: float = 30.0
    need_aware: bool = False
    uncontested_below: float = 0.1
    uncontested_beyond: float | None = None

    def __post_init__(self) -> None:
        for name in ("score", "tie_break"):
            if getattr(self, name) not in SCORES:
                raise ValueError(f"{name} must be one of {SCORES}, got {getattr(self, name)!r}")
        if not (math.isfinite(self.clearance) and self.clearance >= 0):
            raise ValueError(f"clearance must be finite and >= 0 m, got {self.clearance}")
        if not 0.0 <= self.uncontested_below <= 1.0:
            raise ValueError(f"uncontested_below must be in [0, 1], got {self.uncontested_below}")
        beyond = self.uncontested_beyond
        if beyond is not None and not (math.isfinite(beyond) and beyond > 0):
            raise ValueError(f"uncontested_beyond must be None or finite and > 0 m, got {beyond}")
        for name in ("memory_tau", "occupancy_tau"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0 s, got {value}")


# The named strategies (make_strategy, paired): one rule, the variants measured on validation
# seeds (docs/results/planner/README.md).
CONTESTED_VARIANTS = {
    "contested": ContestedParams(),
    "contested_nobar": ContestedParams(clearance=0.0),
    "contested_memory": ContestedParams(score="hand_memory"),
    "contested_occupancy": ContestedParams(score="occupancy"),
    "contested_arms": ContestedParams(score="arm_distance", tie_break="arm_distance",
                                      clearance=0.15),
    "contested_occupancy_clear": ContestedParams(score="occupancy", tie_break="arm_distance",
                                                 clearance=0.20),
    "contested_need": ContestedParams(score="occupancy", tie_break="arm_distance",
                                      clearance=0.20, need_aware=True),
    "contested_occupancy_wide": ContestedParams(score="occupancy", tie_break="arm_distance",
                                                clearance=0.30),
    "contested_need_wide": ContestedParams(score="occupancy", tie_break="arm_distance",
                                           clearance=0.30, need_aware=True),
    "contested_need_arms": ContestedParams(score="occupancy", tie_break="arm_distance",
                                           clearance=0.20, need_aware=True,
                                           uncontested_beyond=0.25),
}


class ContestedStrategy:
    """The most contested block of those free now (module doc).

    Args:
        actions: action ↔ table mapping.
        goal_check: the env's goal check.
        params: :class:`ContestedParams`.
        max_steps: the episode's step budget, for the per-block features (their
            ``steps_left`` column, which the rule does not read).
        num_to_pick: blocks in the bin that end the episode (``need_aware``: the blocks
            still to pick are this less the blocks gone from the table since the first
            decision).
        name: the strategy's name in records.
    """

    def __init__(self, actions: ActionMap, goal_check: GoalCheck,
                 params: ContestedParams = ContestedParams(), max_steps: int = 20,
                 num_to_pick: int = 6, name: str = "contested") -> None:
        if num_to_pick < 1:
            raise ValueError(f"num_to_pick must be >= 1, got {num_to_pick}")
        self.actions, self.goal_check, self.params, self.name = actions, goal_check, params, name
        self.num_to_pick = int(num_to_pick)
        self.features = BlockFeatures(actions.scene, max_steps, params.memory_tau)
        self._arms: list[HumanArmsState] = []
        self._last_choice: int | None = None
        self._first_count: int | None = None

    def reset(self, seed: int | None = None) -> None:
        self.features.reset()
        self._arms.clear()
        self._last_choice = None
        self._first_count = None

    def act(self, view) -> np.ndarray:
        self.features.observe(view.arms)
        if self._arms and float(view.arms.stamp) <= float(self._arms[-1].stamp):
            self._arms[-1] = view.arms
        else:
            self._arms.append(view.arms)
        if self._first_count is None:
            self._first_count = len(view.blocks)
        if not view.blocks:
            return np.zeros(2, dtype=np.float32)
        block = self.choose(view)
        self._last_choice = block.id
        return self.actions.to_action(block.position[:2])

    def choose(self, view):
        """The chosen block of ``view.blocks`` (call after the arms were observed)."""
        free = free_blocks(view, self.goal_check)
        if not free:
            return view.blocks[0]
        rows = self.features.rows(free, view.arms, 0)
        near_now = np.minimum(rows[:, _COLUMN["hand_now"]], rows[:, _COLUMN["forearm_now"]])
        keep = near_now >= self.params.clearance
        if not keep.any():
            keep[:] = True
        retry = np.array([block.id == self._last_choice for block in free])
        if (keep & ~retry).any():
            keep &= ~retry
        now = float(view.arms.stamp)
        contest, ties = (self._contest(name, free, rows, now)
                         for name in (self.params.score, self.params.tie_break))
        if self.params.need_aware and self._uncontested_suffice(view.blocks, now):
            contest, ties = -contest, -ties
        index = [i for i in np.lexsort((ties, contest)) if keep[i]][0]
        return free[int(index)]

    def _uncontested_suffice(self, blocks, now: float) -> bool:
        """Whether the uncontested remaining blocks are at least the blocks still to pick."""
        first = self._first_count if self._first_count is not None else len(blocks)
        needed = self.num_to_pick - (first - len(blocks))
        if self.params.uncontested_beyond is not None:
            distance = self._contest("arm_distance", blocks, None, now)
            uncontested = distance >= self.params.uncontested_beyond
        else:
            uncontested = self._occupancy(blocks, now) <= self.params.uncontested_below
        return int(uncontested.sum()) >= needed

    def _contest(self, score: str, blocks, rows: np.ndarray | None, now: float) -> np.ndarray:
        """(len(blocks),) ``score`` of each block, lower = more contested (``rows``: the
        blocks' feature rows, for the feature scores)."""
        if score == "occupancy":
            return -self._occupancy(blocks, now)
        if score == "arm_distance":
            xy = block_xy(blocks)
            distances = np.array([arm_distances(xy, arms).min(axis=1) for arms in self._arms])
            weights = self._weights(now)
            return weights @ distances / weights.sum()
        return rows[:, _COLUMN[score]]

    def _weights(self, now: float) -> np.ndarray:
        """(remembered states,) decay weights ``exp(−age / occupancy_tau)``."""
        return np.array([math.exp(-max(0.0, now - float(a.stamp)) / self.params.occupancy_tau)
                         for a in self._arms])

    def _occupancy(self, blocks, now: float) -> np.ndarray:
        """(len(blocks),) decayed fraction of the remembered arm states occupying each goal."""
        weights = self._weights(now)
        occupied = np.array([[bool(self.goal_check(block, arms)) for arms in self._arms]
                             for block in blocks], dtype=np.float64)
        return occupied @ weights / weights.sum()
