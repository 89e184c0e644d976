"""``oracle``: a yardstick strategy that knows the episode's future human motion.

Not a product: no robot knows where a human's arms will be. It answers "how few task failures
can any planner reach on this scene?" so a learned planner's gap to logical is read against
the headroom there is. What makes the forecast possible in the twin: a seed's human motion is
a function of scene time only (hrc_sim's human models draw from their own seeded stream and
never see the robot; ``tests/task_rl/test_oracle.py`` checks it on whole pick-and-drops), so a
copy of the model advanced by the control period gives the arms at any future tick.

Rule, per decision, over the remaining blocks (goal check = the env's, e.g. hrc_motion's model
on the pick-and-drop's goal configurations):

1. forecast the arms at offsets ``0, step, 2·step, … window`` and then every ``coarse_step`` up
   to ``horizon`` seconds;
2. *free over the window*: the block's goal check passes at every offset ≤ ``window`` — the time
   its approach, descend, grasp and lift take (their goals are what the executor checks every
   tick). 5 s: a whole pick-and-drop takes 5.5-9.5 s of scene time with the protocol's motion
   settings (docs/results/planner/README.md), of which transfer and release are the last
   ≈ 1.5 s; a 3 s window let the executor find the goal taken 7 s into the task;
3. among those, the block the human takes most over the horizon (largest occupied fraction;
   ties: lowest id) — the easy blocks stay easy, a contested one is free now and maybe not
   later; when no block is free over the window, the one free longest from now (ties: lowest
   id), as nothing else is likely to succeed;
4. a block it chose as free over the window that is still on the table at the next decision
   failed for a reason the human motion does not explain (a missed grasp, a block pushed
   aside, a move that did not converge): for the rest of the episode it is chosen only when no
   other block is free over the window — a deterministic rule would otherwise repeat it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np
from hrc_domain.types import HumanArmsState

from .grid import ActionMap
from .strategies import free_blocks
from .types import GoalCheck


class HumanForecast(Protocol):
    """The human arms in the future of the current decision (a twin's model; never ROS)."""

    def arms_at(self, offsets: Sequence[float]) -> list[HumanArmsState]:
        """The arms ``offsets`` seconds from now (ascending, >= 0), one state per offset."""
        ...


class OracleStrategy:
    """Picks the block whose goal stays free over its expected execution window.

    Args:
        actions: action ↔ table mapping.
        goal_check: the env's goal check.
        window: seconds the block's goals must stay free (execution up to the lift).
        horizon: seconds over which "how contested" is measured.
        step, coarse_step: forecast spacing inside / after the window, seconds.
    """

    name = "oracle"

    def __init__(self, actions: ActionMap, goal_check: GoalCheck, window: float = 5.0,
                 horizon: float = 20.0, step: float = 0.1, coarse_step: float = 0.5) -> None:
        if not 0 < step <= window <= horizon or coarse_step <= 0:
            raise ValueError("need 0 < step <= window <= horizon and coarse_step > 0, got "
                             f"{step}, {window}, {horizon}, {coarse_step}")
        self.actions, self.goal_check = actions, goal_check
        self.window = float(window)
        fine = np.arange(0.0, window + 1e-9, step)
        coarse = np.arange(fine[-1] + coarse_step, horizon + 1e-9, coarse_step)
        self.offsets = np.concatenate([fine, coarse])
        self._in_window = self.offsets <= window + 1e-9
        self._unexplained: set[int] = set()
        self._last_free: int | None = None  # id of the last choice, if free over the window

    def reset(self, seed: int | None = None) -> None:
        self._unexplained.clear()
        self._last_free = None

    def act(self, view) -> np.ndarray:
        if view.forecast is None:
            raise RuntimeError("the oracle needs the twin's human-motion forecast "
                               "(PlannerView.forecast); it runs in-process only")
        if not view.blocks:
            return np.zeros(2, dtype=np.float32)
        if self._last_free is not None and any(b.id == self._last_free for b in view.blocks):
            self._unexplained.add(self._last_free)
        block = view.blocks[self.choose(view.blocks, view.forecast)]
        return self.actions.to_action(block.position[:2])

    def choose(self, blocks, forecast: HumanForecast) -> int:
        """Index into ``blocks`` (ascending id) of the oracle's choice."""
        arms = forecast.arms_at(self.offsets)
        occupied = np.array([[bool(self.goal_check(block, state)) for state in arms]
                             for block in blocks])
        free_window = ~occupied[:, self._in_window].any(axis=1)
        self._last_free = None
        if free_window.any():
            explained = np.array([block.id not in self._unexplained for block in blocks])
            if (free_window & explained).any():
                free_window &= explained
            contested = occupied.mean(axis=1)
            contested[~free_window] = -1.0
            index = int(np.argmax(contested))  # first maximum: the lowest id
            self._last_free = blocks[index].id
            return index
        # np.argmax of a row finds its first occupied offset; a free row counts as the horizon.
        first_occupied = np.where(occupied.any(axis=1), occupied.argmax(axis=1), len(arms))
        return int(np.argmax(first_occupied))


class RolloutOracleStrategy:
    """Tries every accessible block in a forked copy of the twin and takes the best outcome.

    Per decision: the blocks whose goal check passes now are each stepped once in a copy of
    the twin (:func:`hrc_task_rl.core.lookahead.preview_step`: the exact step, human motion,
    motion planner and physics included); the choice is the first by (achieved, fewest
    replans, shortest step, lowest id). A block the check finds occupied is not tried: the env
    fails it without executing. When no tried block would be achieved, a block occupied now
    (the env holds the robot ``occupied_hold`` seconds: the least scene time lost, no motion),
    else the tried block with the highest reward. Greedy over one step with a perfect model: a
    planner that knows only the present can not do better at a decision; one that plans
    several steps ahead could.
    """

    name = "oracle_rollout"

    def __init__(self, actions: ActionMap, goal_check: GoalCheck) -> None:
        self.actions, self.goal_check = actions, goal_check
        self.previews = 0  # lookahead steps taken (cost accounting)

    def reset(self, seed: int | None = None) -> None:
        self.previews = 0

    def act(self, view) -> np.ndarray:
        if view.preview is None:
            raise RuntimeError("the rollout oracle needs the twin's lookahead "
                               "(PlannerView.preview); it runs in-process only")
        if not view.blocks:
            return np.zeros(2, dtype=np.float32)
        return self.actions.to_action(self.choose(view).position[:2])

    def choose(self, view):
        """The chosen block of ``view.blocks``."""
        free = free_blocks(view, self.goal_check)
        tried = [(block, view.preview(self.actions.to_action(block.position[:2])))
                 for block in free]
        self.previews += len(tried)
        free_ids = {block.id for block in free}
        occupied = [block for block in view.blocks if block.id not in free_ids]
        achieved = [(b, o) for b, o in tried if o.achieved]
        if achieved:
            return min(achieved, key=lambda bo: (bo[1].replans, bo[1].duration, bo[0].id))[0]
        if occupied:
            return occupied[0]
        return max(tried, key=lambda bo: (bo[1].reward, -bo[0].id))[0]
