"""Joint trajectory interpolation with ros2_control JointTrajectoryController semantics.

A trajectory is a list of waypoints with ``time_from_start``; it starts at ``start_time``
from the state the controller had then (an implicit first segment from there to waypoint 0).
Between waypoints positions are interpolated linearly, or with cubic Hermite splines when
every waypoint carries velocities (as JTC does). After the last waypoint the last position
is held. A new trajectory replaces the running one (the caller owns that).
"""

from __future__ import annotations

import math

import numpy as np

NOT_FINITE = "trajectory times and positions must be finite (no NaN/inf)"
NOT_INCREASING = "time_from_start must be >= 0 and strictly increasing"
BELOW_LIMITS = "trajectory position below the joint lower limits"
ABOVE_LIMITS = "trajectory position above the joint upper limits"
LIMIT_TOLERANCE = 1e-6  # radians a waypoint may lie beyond a joint limit


def check_one_waypoint(duration: float, values: list, low: list, high: list) -> None:
    """`validate_waypoints` of one waypoint in plain floats (the same acceptance and
    messages): ``duration`` seconds, ``values`` its positions, ``low`` and ``high`` the
    limits with the tolerance already applied. The usual command takes one pass (NaN and
    inf fail the comparisons); anything else is checked in validate_waypoints' order."""
    if 0.0 <= duration < math.inf and all(
            lo <= v <= hi for v, lo, hi in zip(values, low, high, strict=True)):
        return
    if not (math.isfinite(duration) and all(map(math.isfinite, values))):
        raise ValueError(NOT_FINITE)
    if duration < 0:
        raise ValueError(NOT_INCREASING)
    if any(v < lo for v, lo in zip(values, low, strict=True)):
        raise ValueError(BELOW_LIMITS)
    if any(v > hi for v, hi in zip(values, high, strict=True)):
        raise ValueError(ABOVE_LIMITS)


def validate_waypoints(times, positions, velocities=None, dof: int = 7,
                       q_min=None, q_max=None, tolerance: float = LIMIT_TOLERANCE):
    """Check and convert waypoints; returns float arrays (N,), (N, dof), (N, dof) or None.

    Raises ValueError with a message naming what is wrong (shape, NaN/inf, ordering, limits).
    """
    times = np.asarray(times, dtype=float)
    positions = np.asarray(positions, dtype=float)
    if times.ndim != 1 or len(times) == 0:
        raise ValueError("a trajectory needs at least one waypoint (times shape (N,))")
    if positions.shape != (len(times), dof):
        raise ValueError(f"positions must have shape ({len(times)}, {dof}), got {positions.shape}")
    if not (np.isfinite(times).all() and np.isfinite(positions).all()):
        raise ValueError(NOT_FINITE)
    if times[0] < 0 or (np.diff(times) <= 0).any():
        raise ValueError(NOT_INCREASING)
    if q_min is not None and (positions < np.asarray(q_min) - tolerance).any():
        raise ValueError(BELOW_LIMITS)
    if q_max is not None and (positions > np.asarray(q_max) + tolerance).any():
        raise ValueError(ABOVE_LIMITS)
    if velocities is not None:
        velocities = np.asarray(velocities, dtype=float)
        if velocities.shape != positions.shape:
            raise ValueError(f"velocities must have shape {positions.shape}")
        if not np.isfinite(velocities).all():
            raise ValueError("trajectory velocities must be finite")
    return times, positions, velocities


class TrajectoryFollower:
    """Samples the desired joint state of one trajectory at any time.

    Args:
        start_time: seconds (sim time) at which time_from_start = 0.
        start_positions: (dof,) radians, the controller's state at start_time.
        times: (N,) seconds from start, strictly increasing.
        positions: (N, dof) radians.
        velocities: optional (N, dof) rad/s (then cubic interpolation).
        start_velocities: (dof,) rad/s at start_time, used by the cubic first segment.
        validated: the waypoints are `validate_waypoints` output already (float arrays).
    """

    def __init__(self, start_time: float, start_positions, times, positions,
                 velocities=None, start_velocities=None, validated: bool = False) -> None:
        if not validated:  # (the World validated them already)
            times, positions, velocities = validate_waypoints(
                times, positions, velocities, dof=len(np.asarray(start_positions)))
        start_positions = np.asarray(start_positions, dtype=float)
        if times[0] > 0:
            # The implicit segment from the current state to the first waypoint.
            times = np.concatenate([[0.0], times])
            positions = np.vstack([start_positions, positions])
            if velocities is not None:
                v0 = (np.zeros_like(start_positions) if start_velocities is None
                      else np.asarray(start_velocities, dtype=float))
                velocities = np.vstack([v0, velocities])
        self._set(start_time, times, positions, velocities)

    def _set(self, start_time: float, times: np.ndarray, positions: np.ndarray,
             velocities: np.ndarray | None) -> None:
        """Hold the (implicit segment included) waypoints and what sampling precomputes."""
        self.start_time = float(start_time)
        self.times = times
        self.positions = positions
        self.velocities = velocities
        self._segment = self._linear_segment()
        self._segment_floats = None

    def _linear_segment(self) -> tuple | None:
        """(t0, t1, q0, q1, q1 - q0, (q1 - q0) / (t1 - t0)) of a linear trajectory of one
        segment, else None: what `sample` computes for it on every call (the World samples
        every physics step), computed once with the same operations."""
        if self.velocities is not None or len(self.times) != 2:
            return None
        t0, t1 = float(self.times[0]), float(self.times[1])
        q0, q1 = self.positions[0], self.positions[1]
        change = q1 - q0
        return t0, t1, q0, q1, change, change / (t1 - t0)

    @classmethod
    def one_waypoint(cls, start_time: float, start_positions: np.ndarray, duration: float,
                     position: np.ndarray) -> TrajectoryFollower:
        """The follower of one validated waypoint ``position`` (dof,) at ``duration`` s,
        linear (no velocities): what the constructor builds of ``times=[duration]``."""
        follower = cls.__new__(cls)
        if duration > 0:
            times = np.array([0.0, duration])
            positions = np.array([start_positions, position], dtype=float)
        else:
            times, positions = np.array([duration]), np.array([position], dtype=float)
        follower._set(start_time, times, positions, None)
        return follower

    @property
    def end_time(self) -> float:
        """Sim time (s) of the last waypoint."""
        return self.start_time + float(self.times[-1])

    @property
    def final_positions(self) -> np.ndarray:
        return self.positions[-1].copy()

    def sample_floats(self, t: float) -> tuple[list, list]:
        """`sample` as lists of Python floats, the same values (the dynamic World commands
        the motors with them every physics step; PyBullet reads lists faster than arrays)."""
        segment = self._segment
        if segment is None:
            q, qd = self.sample(t)
            return q.tolist(), qd.tolist()
        floats = self._segment_floats
        if floats is None:
            floats = self._segment_floats = tuple(
                value.tolist() for value in (segment[2], segment[3], segment[4], segment[5]))
        t0, t1 = segment[0], segment[1]
        q0, q1, change, velocity = floats
        local = t - self.start_time
        if local <= t0:
            return list(q0), [0.0] * len(q0)
        if local >= t1:
            return list(q1), [0.0] * len(q1)
        # Element-wise as numpy's q0 + s * change: one multiply, then one add, per joint.
        s = (local - t0) / (t1 - t0)
        return [a + s * c for a, c in zip(q0, change, strict=True)], list(velocity)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Desired (positions (dof,), velocities (dof,)) at sim time ``t`` seconds."""
        local = t - self.start_time
        segment = self._segment
        if segment is not None:  # the general path below, for its one linear segment
            t0, t1, q0, q1, change, velocity = segment
            if local <= t0:
                return q0.copy(), np.zeros(len(q0))
            if local >= t1:
                return q1.copy(), np.zeros(len(q1))
            return q0 + ((local - t0) / (t1 - t0)) * change, velocity.copy()
        times = self.times
        if local <= times[0]:
            return self.positions[0].copy(), np.zeros(self.positions.shape[1])
        if local >= times[-1]:
            return self.positions[-1].copy(), np.zeros(self.positions.shape[1])
        k = int(np.searchsorted(times, local, side="right")) - 1
        duration = times[k + 1] - times[k]
        s = (local - times[k]) / duration
        q0, q1 = self.positions[k], self.positions[k + 1]
        if self.velocities is None:
            return q0 + s * (q1 - q0), (q1 - q0) / duration
        v0, v1 = self.velocities[k] * duration, self.velocities[k + 1] * duration
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        q = h00 * q0 + h10 * v0 + h01 * q1 + h11 * v1
        dh00, dh10 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1
        dh01, dh11 = -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
        qd = (dh00 * q0 + dh10 * v0 + dh01 * q1 + dh11 * v1) / duration
        return q, qd
