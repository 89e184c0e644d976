"""Where the human arms will be by the end of the next control tick (beyond the paper).

The robot acts on the latest observation, but the arms keep moving during the tick the
command takes: a waypoint checked free against the arms *now* can be touched by an arm that
moves on during the tick (in hrc_sim: up to ``speed x period`` = 1 cm at 0.3 m/s and 30 Hz,
the whole safety inflation's half). `swept_arms` adds, to the observed primitives, each one
moved on by its velocity (estimated from the two latest observations) for one ``horizon``;
the collision checker then holds both, so planning, the goal check, following and retreat
all see the region the arm occupies now and at the end of the tick. A still arm adds
nothing (no duplicate primitive), so static scenes are checked exactly as before.
"""

from __future__ import annotations

from math import sqrt

import numpy as np
from hrc_domain.types import HumanArmsState

from . import kernels
from .obstacles import HumanObstacles

_STILL = 1e-6  # metres; a primitive that moves less than this per horizon is not duplicated


def _same_layout(a: HumanArmsState, b: HumanArmsState) -> bool:
    return a.layout() == b.layout()


def _displacements(previous: HumanArmsState | None, current: HumanArmsState, horizon: float,
                   max_speed: float, change: np.ndarray | None = None
                   ) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """Per primitive of ``current``, the (3,) displacements of its start and end over
    ``horizon`` seconds at the velocity ``previous`` -> ``current`` (each capped at
    ``max_speed * horizon`` metres); None without a usable ``previous``. ``change``: the
    `_change` of the two (computed here if not given)."""
    if not _comparable(previous, current):
        return None
    scale = horizon / (current.stamp - previous.stamp)
    cap = max_speed * horizon
    # Rows start_0, end_0, start_1, ...: element-wise the same as one vector at a time.
    steps = (_change(previous, current) if change is None else change) * scale
    moves = []
    for step in steps:
        length = sqrt(step.dot(step))  # = np.linalg.norm(step), bit for bit, cheaper
        moves.append(step * (cap / length) if length > cap else step)
    return list(zip(moves[0::2], moves[1::2]))


def _comparable(previous: HumanArmsState | None, current: HumanArmsState) -> bool:
    """``previous`` gives ``current`` a velocity: earlier, and the same primitives."""
    return (previous is not None and previous.stamp < current.stamp
            and _same_layout(previous, current))


def _change(previous: HumanArmsState, current: HumanArmsState) -> np.ndarray:
    """(2H, 3) displacement of every end point from ``previous`` to ``current``."""
    return _end_points(current) - _end_points(previous)


def _end_points(arms: HumanArmsState) -> np.ndarray:
    """(2H, 3) start and end of each primitive, interleaved."""
    start, end, _ = arms.arrays()
    points = np.empty((2 * len(start), 3))
    points[0::2], points[1::2] = start, end
    return points


def swept_arms(previous: HumanArmsState | None, current: HumanArmsState, horizon: float,
               max_speed: float, copies: int = 1) -> HumanArmsState:
    """``current``'s primitives plus each moved on by ``horizon`` seconds of its velocity.

    The velocity of each primitive's two end points comes from ``previous`` -> ``current``
    (same primitives in the same order; otherwise, or without an earlier stamp, no
    prediction); its displacement is capped at ``max_speed * horizon`` metres (a jump in the
    data is not extrapolated into a leap). ``copies`` > 1 also adds the primitive at
    k / copies of that displacement (k = 1 .. copies - 1), so a long horizon is covered
    without gaps. Returns a HumanArmsState stamped like ``current``.
    """
    displacements = _displacements(previous, current, horizon, max_speed)
    if displacements is None:
        return current
    predicted = []
    fractions = _fractions(copies)
    for now, moves in zip(current.capsules, displacements):
        if _moves(moves):
            predicted.extend(now.moved_many(fractions * moves[0], fractions * moves[1]))
    return HumanArmsState(current.stamp, tuple(current.capsules) + tuple(predicted))


def _fractions(copies: int) -> np.ndarray:
    """(copies, 1) column of k / copies for k = 1 .. copies (the same doubles as Python's
    k / copies): row k of ``fractions * move`` is the k-th copy's displacement, element-wise
    as one copy at a time."""
    return (np.arange(1, copies + 1) / copies)[:, None]


def _moves(moves: tuple[np.ndarray, np.ndarray]) -> bool:
    """A primitive whose (start, end) displacements are these moves more than `_STILL`."""
    return max(sqrt(m.dot(m)) for m in moves) > _STILL


def swept_obstacles(previous: HumanArmsState | None, current: HumanArmsState,
                    now: HumanObstacles, horizon: float, max_speed: float,
                    copies: int = 1) -> HumanObstacles:
    """`swept_arms` as arrays: the primitives of ``swept_arms(previous, current, horizon,
    max_speed, copies)`` in the same order with the same values, without a Capsule per copy
    (compiled: kernels.py, the same bits as `_swept_obstacles_numpy`). ``now``:
    ``current``'s primitives as HumanObstacles."""
    return swept_obstacles_twice(previous, current, now, (horizon, 0.0), (copies, 0),
                                 max_speed)[0]


def swept_obstacles_twice(previous: HumanArmsState | None, current: HumanArmsState,
                          now: HumanObstacles, horizons: tuple[float, float],
                          copies: tuple[int, int], max_speed: float
                          ) -> tuple[HumanObstacles, HumanObstacles]:
    """`swept_obstacles` over two horizons (seconds) with their ``copies``, in one compiled
    call (kernels.two_sweeps); a second ``copies`` of 0 gives ``now`` for the second."""
    if not _comparable(previous, current):
        return now, now
    elapsed = current.stamp - previous.stamp
    old_start, old_end, _ = previous.arrays()
    (first, second), (first_copies, second_copies) = horizons, copies
    swept = kernels.two_sweeps(now.start, now.end, now.radius, old_start, old_end,
                               first / elapsed, max_speed * first, first_copies,
                               second / elapsed, max_speed * second, second_copies, _STILL)
    return tuple(now if len(radius) == len(now) else HumanObstacles(start, end, radius)
                 for start, end, radius in (swept[:3], swept[3:]))


def _swept_obstacles_numpy(previous: HumanArmsState | None, current: HumanArmsState,
                           now: HumanObstacles, horizon: float, max_speed: float,
                           copies: int = 1, change: np.ndarray | None = None
                           ) -> HumanObstacles:
    """The numpy form of `swept_obstacles` (the reference of the compiled one)."""
    displacements = _displacements(previous, current, horizon, max_speed, change)
    if displacements is None:
        return now
    rows = [i for i, moves in enumerate(displacements) if _moves(moves)]
    if not rows:
        return now
    fractions = _fractions(copies)[None]  # (1, copies, 1)
    start_moves = np.array([displacements[i][0] for i in rows])[:, None]  # (M, 1, 3)
    end_moves = np.array([displacements[i][1] for i in rows])[:, None]
    starts = now.start[rows][:, None] + fractions * start_moves  # (M, copies, 3)
    ends = now.end[rows][:, None] + fractions * end_moves
    return HumanObstacles(np.vstack([now.start, starts.reshape(-1, 3)]),
                          np.vstack([now.end, ends.reshape(-1, 3)]),
                          np.concatenate([now.radius, np.repeat(now.radius[rows], copies)]))


def obstacles_after(previous: HumanArmsState | None, current: HumanArmsState,
                    now: HumanObstacles, horizon: float, max_speed: float,
                    change: np.ndarray | None = None) -> HumanObstacles:
    """`arms_after` as arrays (``now`` and ``change`` as in `swept_obstacles`; compiled,
    the same bits as `_obstacles_after_numpy`)."""
    if not _comparable(previous, current):
        return now
    change = _change(previous, current) if change is None else change
    start, end = kernels.moved(now.start, now.end, change,
                               horizon / (current.stamp - previous.stamp), max_speed * horizon)
    return HumanObstacles(start, end, now.radius)


def _obstacles_after_numpy(previous: HumanArmsState | None, current: HumanArmsState,
                           now: HumanObstacles, horizon: float, max_speed: float,
                           change: np.ndarray | None = None) -> HumanObstacles:
    """The numpy form of `obstacles_after` (the reference of the compiled one)."""
    displacements = _displacements(previous, current, horizon, max_speed, change)
    if displacements is None:
        return now
    start_moves = np.array([moves[0] for moves in displacements])
    end_moves = np.array([moves[1] for moves in displacements])
    return HumanObstacles(now.start + start_moves, now.end + end_moves, now.radius)


def arms_after(previous: HumanArmsState | None, current: HumanArmsState, horizon: float,
               max_speed: float) -> HumanArmsState:
    """``current``'s primitives each moved on by ``horizon`` seconds of its velocity (the
    arms where they will be then, not swept; velocity and cap as in `swept_arms`), stamped
    like ``current``; ``current`` itself without a usable ``previous``."""
    displacements = _displacements(previous, current, horizon, max_speed)
    if displacements is None:
        return current
    return HumanArmsState(current.stamp, tuple(
        now.moved(*moves) for now, moves in zip(current.capsules, displacements)))
