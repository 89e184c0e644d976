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

_STILL = 1e-6  # metres; a primitive that moves less than this per horizon is not duplicated


def _same_layout(a: HumanArmsState, b: HumanArmsState) -> bool:
    return len(a.capsules) == len(b.capsules) and all(
        (x.side, x.kind) == (y.side, y.kind) for x, y in zip(a.capsules, b.capsules))


def _displacements(previous: HumanArmsState | None, current: HumanArmsState, horizon: float,
                   max_speed: float) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """Per primitive of ``current``, the (3,) displacements of its start and end over
    ``horizon`` seconds at the velocity ``previous`` -> ``current`` (each capped at
    ``max_speed * horizon`` metres); None without a usable ``previous``."""
    if (previous is None or previous.stamp >= current.stamp
            or not _same_layout(previous, current)):
        return None
    scale = horizon / (current.stamp - previous.stamp)
    cap = max_speed * horizon
    # Rows start_0, end_0, start_1, ...: element-wise the same as one vector at a time.
    steps = (_end_points(current) - _end_points(previous)) * scale
    moves = []
    for step in steps:
        length = sqrt(step.dot(step))  # = np.linalg.norm(step), bit for bit, cheaper
        moves.append(step * (cap / length) if length > cap else step)
    return list(zip(moves[0::2], moves[1::2]))


def _end_points(arms: HumanArmsState) -> np.ndarray:
    """(2H, 3) start and end of each primitive, interleaved."""
    return np.array([point for capsule in arms.capsules for point in (capsule.start,
                                                                        capsule.end)])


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
    # k / copies for k = 1 .. copies (the same doubles as Python's k / copies), as a column:
    # row k of f * move is the k-th copy's displacement, element-wise as one copy at a time.
    fractions = (np.arange(1, copies + 1) / copies)[:, None]
    for now, moves in zip(current.capsules, displacements):
        if max(sqrt(m.dot(m)) for m in moves) > _STILL:
            predicted.extend(now.moved_many(fractions * moves[0], fractions * moves[1]))
    return HumanArmsState(current.stamp, tuple(current.capsules) + tuple(predicted))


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
