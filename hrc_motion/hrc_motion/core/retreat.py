"""Retreat (evasion) step of the executor: move away from a human arm instead of holding.

Beyond the paper. Algorithm 1 holds the robot while it plans, while its next waypoints are
blocked and while an arm reaches into it; holding is safe against a static human only — a
human arm keeps moving and walks into the still robot. When the robot would hold on fresh
data and its clearance to the human arms is below the executor's ``retreat_margin``, it takes
one control tick's joint step that maximises the clearance instead (`choose_retreat`).

A step is only ever taken to a configuration the collision checker accepts, through a motion
it accepts (sampled at the executor's ``check_resolution``, one batched call — the standard
the executor applies to its own waypoints), within the joint position limits and one tick's
joint velocity limit, and only if every sampled configuration of the motion is farther from
the arms than the start; otherwise the robot holds as before. When an arm has already reached
into the inflated robot (the start is rejected), the way out necessarily crosses the inflated
band: then the configurations on the way (not the target, which the checker must accept) are
only required to be free of the table and the bin and farther from the arm than the start;
and when no target within one tick leaves the inflated band (every option, holding included,
is then a configuration the inflated checker rejects), the executor takes the best target
that does not touch the arms without the inflation.

Candidates (`retreat_candidates`), all one tick's step at most ``max_step`` per joint:
each joint alone in both directions; back along the recently travelled path; towards the home
pose (up and back from the table); up the clearance's gradient (`clearance_ascent`); the hand
straight up and up-and-sideways (Cartesian, through the Jacobian); and
``random_count`` random directions (seeded); plus shorter copies of each (``partial_steps``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from hrc_domain.panda import Q_HOME, Q_MAX, Q_MIN

# (N, 7) configurations -> (N,) metres to the nearest human primitive (inflation not
# subtracted; <= 0: contact; -inf or less than now: a configuration not worth taking).
ClearanceFunction = Callable[[np.ndarray], np.ndarray]
# (N, 7) configurations -> (N,) bool, True when the collision checker accepts them.
ValidityFunction = Callable[[np.ndarray], np.ndarray]
# (K, N, 7) configurations -> (K, N) metres: row k against the human arms as predicted k + 1
# control ticks ahead (not swept; inflation not subtracted).
TimedClearanceFunction = Callable[[np.ndarray], np.ndarray]

_LIMIT_SLACK = 1e-3  # radians kept from the joint limits (the world rejects waypoints beyond)


def _scaled_to_step(direction: np.ndarray, max_step: np.ndarray) -> np.ndarray:
    """(C, 7) directions scaled so the largest joint uses its whole (7,) ``max_step``."""
    ratio = np.max(np.abs(direction) / max_step, axis=-1, keepdims=True)
    return np.divide(direction, ratio, out=np.zeros_like(direction), where=ratio > 1e-12)


def retreat_candidates(
    q_now: np.ndarray,
    max_step: np.ndarray,
    rng: np.random.Generator,
    random_count: int,
    trail: np.ndarray | None = None,
    ascent: np.ndarray | None = None,
    partial_steps: tuple[float, ...] = (),
    lift: np.ndarray | None = None,
) -> np.ndarray:
    """(C, 7) candidate steps (radians, |step_j| <= max_step_j) from the (7,) ``q_now``.

    ``trail``: (T, 7) recently measured configurations, oldest first; the step back towards
    each of them is a candidate (retracing the travelled path is free of the arms that were
    there then, and often still). ``ascent``: (7,) a direction that increases the clearance
    (`clearance_ascent`), a candidate too. ``partial_steps``: fractions (0, 1) of every
    candidate added as well — near the table or a joint limit a shorter step in a good
    direction can be valid where the full one is not. ``lift``: (L, 7) joint directions that
    raise the hand (`kinematics.cartesian_directions`): the human arms move over the table,
    so up is the way out that no joint limit or base corners (a greedy step sideways can).
    """
    axis = np.diag(max_step)
    directions = [axis, -axis, _scaled_to_step((Q_HOME - q_now)[None], max_step)]
    if trail is not None and len(trail):
        directions.append(_scaled_to_step(np.asarray(trail, dtype=float) - q_now, max_step))
    if ascent is not None:
        directions.append(_scaled_to_step(np.asarray(ascent, dtype=float)[None], max_step))
    if lift is not None and len(lift):
        directions.append(_scaled_to_step(np.asarray(lift, dtype=float), max_step))
    if random_count:
        directions.append(_scaled_to_step(rng.normal(size=(random_count, 7)), max_step))
    steps = np.vstack(directions)
    steps = np.vstack([steps] + [fraction * steps for fraction in partial_steps])
    return steps[np.max(np.abs(steps), axis=1) > 1e-9]


def clearance_ascent(q_now: np.ndarray, clearance: ClearanceFunction,
                     delta: float = 1e-3) -> np.ndarray | None:
    """(7,) central-difference gradient of the clearance at ``q_now`` (metres per radian,
    one batched call of 14 configurations), or None where it is not finite or zero (a
    self-colliding neighbour, no arm near)."""
    q_now = np.asarray(q_now, dtype=float)
    offsets = np.vstack([np.eye(7), -np.eye(7)]) * delta
    values = np.asarray(clearance(q_now + offsets), dtype=float)
    with np.errstate(invalid="ignore"):  # inf - inf: no arm within range
        gradient = (values[:7] - values[7:]) / (2 * delta)
    if not np.all(np.isfinite(gradient)) or not np.any(gradient):
        return None
    return gradient


def choose_retreat(
    q_now: np.ndarray,
    steps: np.ndarray,
    configs_valid: ValidityFunction,
    clearance: ClearanceFunction,
    resolution: float,
    way_valid: ValidityFunction | None = None,
    drift: np.ndarray | None = None,
    extend_ticks: int = 0,
    extend_valid: ValidityFunction | None = None,
    timed_clearance: TimedClearanceFunction | None = None,
    accel: np.ndarray | None = None,
    preferred: np.ndarray | None = None,
    good_enough: float = np.inf,
) -> tuple[np.ndarray | None, float]:
    """The best retreat target from ``q_now`` among ``q_now + steps``, or None.

    A candidate qualifies when its target stays within the joint limits and every
    configuration of its straight motion after ``q_now`` (sampled at most ``resolution`` rad
    apart per joint, target included) is accepted by ``configs_valid``. Its score is the
    smallest clearance along that motion; the best score wins if it beats the clearance at
    ``q_now`` (otherwise holding is at least as good). One batched call of each function.
    ``way_valid``: given, it replaces ``configs_valid`` for the configurations before the
    target (the escape from a rejected start, module doc).
    ``drift``: (7,) the robot's displacement over the last tick. A moving robot does not
    turn on the spot: its real path bends from this drift towards the target (a full-speed
    reversal lags by up to a tick's step in the simulated Panda), so the motion from
    ``q_now + drift`` to the target is sampled, checked and scored as well; the bar a
    candidate must beat is then holding's, whose motion drifts too (the clearance at
    ``q_now`` and along the drift).
    ``extend_ticks``: a candidate also scores no more than the clearance at ``q_now +
    extend_ticks * step`` (joint-clipped; -inf where ``extend_valid`` rejects it), so a
    direction that leads out of the arms' sweep beats one that gains a millimetre into a
    corner; the winner must still gain on ``q_now`` over its one-tick motion.
    ``timed_clearance`` (with ``extend_ticks`` K): where the direction leads is judged in
    time instead: the robot at ``q_now + k * step`` against the arms as predicted k ticks on
    (k = 1 .. K; it stops at the last configuration ``extend_valid`` accepts), scored by the
    smallest of those K clearances; holding (the robot stays at ``q_now + drift``) is scored
    the same way, and the winner must beat holding's score, not only gain on ``q_now`` over
    one tick. Against a moving arm the swept region holds the whole horizon at once, so a
    robot inside it sees every direction as bad; in time, retreating ahead of the arm faster
    than it comes is a gain (``clearance`` then judges the one-tick motion only).
    ``accel``: (7,) radians per tick the robot's per-tick step can change by (with
    ``timed_clearance``): the way there is then rolled out from the ``drift`` as the robot
    follows it — a reversal stalls before it gets going — instead of at full step from the
    first tick, so a direction the robot is already moving in wins over a marginally better
    one it cannot start in time (choosing those every tick left it stalled in place).
    ``preferred``: (C,) bool over ``steps``; the best preferred candidate wins instead of the
    best overall when its score is at least ``good_enough`` metres (and it beats holding):
    a preference that never costs clearance below that bar.

    Returns:
        ((7,) target or None, the winner's clearance in metres or -inf).
    """
    q_now = np.asarray(q_now, dtype=float)
    targets = np.clip(q_now + steps, Q_MIN + _LIMIT_SLACK, Q_MAX - _LIMIT_SLACK)
    moves = targets - q_now
    moving = np.max(np.abs(moves), axis=1) > 1e-9
    targets, moves = targets[moving], moves[moving]
    if preferred is not None:
        preferred = np.asarray(preferred, dtype=bool)[moving]
    if len(targets) == 0:
        return None, -np.inf
    samples_per_move = max(1, int(np.ceil(np.max(np.abs(moves)) / resolution)))
    fractions = np.arange(1, samples_per_move + 1) / samples_per_move  # target last
    samples = q_now + fractions[None, :, None] * moves[:, None, :]  # (C, S, 7)
    drifting = np.zeros((0, 7))
    if drift is not None and np.max(np.abs(drift)) > 1e-9:
        drifted = np.clip(q_now + np.asarray(drift, dtype=float), Q_MIN, Q_MAX)
        count = max(1, int(np.ceil(np.max(np.abs(drifted - q_now)) / resolution)))
        drifting = q_now + (np.arange(1, count + 1) / count)[:, None] * (drifted - q_now)
        bends = targets - drifted
        count = max(1, int(np.ceil(np.max(np.abs(bends)) / resolution)))
        # Strictly between the drifted state (the unavoidable part: holding drifts the same)
        # and the target.
        bend_fractions = np.arange(1, count) / count
        if count > 1:
            bent = drifted + bend_fractions[None, :, None] * bends[:, None, :]  # (C, B, 7)
            samples = np.concatenate([bent, samples], axis=1)  # the target stays last
    flat = samples.reshape(-1, 7)
    if way_valid is None:
        valid = np.asarray(configs_valid(flat), dtype=bool).reshape(len(targets), -1)
    else:
        way = np.asarray(way_valid(samples[:, :-1].reshape(-1, 7)), dtype=bool)
        valid = np.hstack([way.reshape(len(targets), -1),
                           np.asarray(configs_valid(targets), dtype=bool)[:, None]])
    valid = valid.all(axis=1)
    if timed_clearance is not None and extend_ticks > 0:
        return _choose_in_time(q_now, targets, moves, flat, valid, drift, drifting, clearance,
                               extend_ticks, extend_valid, timed_clearance, accel, preferred,
                               good_enough)
    ahead = np.zeros((0, 7))
    if extend_ticks > 0:
        ahead = np.clip(q_now + extend_ticks * moves, Q_MIN, Q_MAX)
    both = np.asarray(clearance(np.vstack([q_now[None], drifting, ahead, flat])), dtype=float)
    # The bar is holding's clearance; holding does not stop a moving robot either: it drifts
    # on towards the last command.
    current = both[: 1 + len(drifting)].min()
    both = both[len(drifting):]
    along = both[1 + len(ahead):].reshape(len(targets), -1).min(axis=1)
    score = np.where(valid, along, -np.inf)
    if extend_ticks > 0:
        # Where the direction leads: its clearance ``extend_ticks`` steps on (a way out, not
        # one tick's gain into a corner), where the robot can be (free of table and bin).
        reachable = (np.ones(len(ahead), dtype=bool) if extend_valid is None
                     else np.asarray(extend_valid(ahead), dtype=bool))
        leads = np.where(reachable, both[1:1 + len(ahead)], -np.inf)
        if np.any(np.isfinite(np.minimum(score, leads))):
            score = np.minimum(score, leads)
    best = _best(score, preferred, good_enough)
    if not np.isfinite(score[best]) or along[best] <= current:
        return None, -np.inf
    return targets[best], float(score[best])


def _best(score: np.ndarray, preferred: np.ndarray | None, good_enough: float) -> int:
    """Index of the winning score: the best preferred one if it reaches ``good_enough``,
    else the best of all."""
    if preferred is not None and np.any(preferred):
        candidate = int(np.flatnonzero(preferred)[np.argmax(score[preferred])])
        if score[candidate] >= good_enough:
            return candidate
    return int(np.argmax(score))


def _rollout(q_now: np.ndarray, moves: np.ndarray, drift: np.ndarray | None, ticks: int,
             accel: np.ndarray | None) -> np.ndarray:
    """(K, C, 7) configurations k = 1 .. K ticks on while stepping by the (C, 7) ``moves``:
    at full step from the first tick without ``accel``; else from the (7,) ``drift`` as the
    initial step, changing by at most ``accel`` per tick (joint-clipped)."""
    if accel is None:
        ks = np.arange(1, ticks + 1)
        return np.clip(q_now + ks[:, None, None] * moves[None], Q_MIN, Q_MAX)
    step = np.zeros_like(moves) + (0.0 if drift is None else np.asarray(drift, dtype=float))
    q = np.broadcast_to(q_now, moves.shape)
    ahead = []
    for _ in range(ticks):
        step = step + np.clip(moves - step, -accel, accel)
        q = np.clip(q + step, Q_MIN, Q_MAX)
        ahead.append(q)
    return np.stack(ahead)


def _choose_in_time(q_now, targets, moves, flat, valid, drift, drifting, clearance,
                    ticks, extend_valid, timed_clearance, accel, preferred=None,
                    good_enough=np.inf) -> tuple[np.ndarray | None, float]:
    """`choose_retreat`'s scoring with ``timed_clearance`` (see there)."""
    count = len(targets)
    ks = np.arange(1, ticks + 1)
    ahead = _rollout(q_now, moves, drift, ticks, accel)  # (K, C, 7)
    if extend_valid is not None:
        reachable = np.asarray(extend_valid(ahead.reshape(-1, 7)), dtype=bool).reshape(ticks,
                                                                                      count)
        # The robot goes on while the way is free of the table and the bin, then stays.
        last = np.maximum(np.cumprod(reachable, axis=0).sum(axis=0) - 1, 0)  # (C,)
        ahead = ahead[np.minimum(ks[:, None] - 1, last[None]), np.arange(count)[None]]
    held = q_now if drift is None else np.clip(q_now + np.asarray(drift, dtype=float),
                                               Q_MIN, Q_MAX)
    timed = np.asarray(timed_clearance(np.concatenate(
        [np.broadcast_to(held, (ticks, 1, 7)), ahead], axis=1)), dtype=float)  # (K, 1 + C)
    now = np.asarray(clearance(np.vstack([q_now[None], drifting, flat])), dtype=float)
    along = now[1 + len(drifting):].reshape(count, -1).min(axis=1)
    holding = min(float(now[: 1 + len(drifting)].min()), float(timed[:, 0].min()))
    score = np.where(valid, np.minimum(along, timed[:, 1:].min(axis=0)), -np.inf)
    best = _best(score, preferred, good_enough)
    if not np.isfinite(score[best]) or score[best] <= holding:
        return None, -np.inf
    return targets[best], float(score[best])
