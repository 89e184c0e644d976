"""Time parametrisation of a joint path into one waypoint per control tick."""

from __future__ import annotations

import numpy as np

from . import kernels


def per_tick_waypoints(path: np.ndarray, max_step: np.ndarray) -> np.ndarray:
    """Time-parametrise a (N, 7) joint path into one waypoint per control tick.

    The path is followed at the largest constant speed for which no joint moves more than
    `max_step` (7,) radians per tick (its velocity limit times the control period); the
    waypoints keep every corner of the path within that step. Returns the (K, 7) waypoints
    *after* path[0] (the current state), ending exactly at path[-1]; K = 0 for a path that
    does not move. Compiled (kernels.py: the same bits as `_per_tick_waypoints_numpy`; the
    executor calls it every control tick).
    """
    path = np.asarray(path, dtype=float)
    if len(path) < 2:
        return np.empty((0, path.shape[-1]))
    if np.ndim(max_step) == 0:
        max_step = np.full(path.shape[-1], max_step, dtype=float)
    waypoints, total = kernels.per_tick_waypoints(path, max_step)
    if total < 0:  # a non-finite tick time: numpy's own error
        return _per_tick_waypoints_numpy(path, max_step)
    return waypoints


def _per_tick_waypoints_numpy(path: np.ndarray, max_step: np.ndarray) -> np.ndarray:
    """`per_tick_waypoints` in numpy (the reference of the compiled one)."""
    path = np.asarray(path, dtype=float)
    if len(path) < 2:
        return np.empty((0, path.shape[-1]))
    # Ticks each segment needs at full speed, then uniform sampling of that "tick time".
    segment_ticks = np.max(np.abs(np.diff(path, axis=0)) / max_step, axis=1)
    elapsed = np.concatenate([[0.0], np.cumsum(segment_ticks)])
    total = int(np.ceil(elapsed[-1] - 1e-9))
    if total == 0:
        return np.empty((0, path.shape[1]))
    samples = np.linspace(0.0, elapsed[-1], total + 1)[1:]
    waypoints = np.empty((total, path.shape[1]))
    for joint in range(path.shape[1]):
        waypoints[:, joint] = np.interp(samples, elapsed, path[:, joint])
    waypoints[-1] = path[-1]
    return waypoints
