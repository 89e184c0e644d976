"""re-RRT* execution (paper Algorithm 1) and the fixed-frequency replanner it is compared to.

One `Executor.move_to(q_goal)` drives the robot to a joint-space goal, one control tick at a
time, through a `RobotInterface` (in-process World or ROS: identical logic). Each tick:

1. Observe the human arms. No observation, or one whose stamp is more than
   ``max_obstacle_age`` seconds of robot time away -> **hold** this tick (stale data never
   moves the robot). A fresh one goes to the checker together with the arms extrapolated
   one tick ahead (``predict_arms``, beyond the paper: arm_prediction.py), so every check
   below covers where an arm is now and where it will be when the tick's command is done.
2. ``Collision_Check(q_M)``: the goal configuration is occupied -> stop and fail
   (``goal_collision``).
3. Strategy ``re-rrt``: ``Collision_Check`` the next ``lookahead`` (m) waypoints (and the motion
   through them at ``check_resolution``). Any occupied ->
   replan from the current state and count one replanning request. Otherwise follow: send the
   first waypoint and delete it.
   Strategy ``fixed-k``: replan after every ``replan_period`` (k) ticks of following,
   regardless of the arms (ticks spent holding for the planning latency do not count, or a
   k shorter than the latency would never move); between replans follow — but the next
   waypoint is still checked and the robot holds instead of sending one the checker rejects
   (the safety rule holds for every strategy). ``fixed_k_checks=False`` is the paper's
   fixed-frequency baseline of Fig. 3 as published — between replans it follows its path
   without checking it (no waypoint, engulfment or settle check; the goal is still checked):
   a comparison for bench/replanning_dilemma.py only, which no node exposes.
4. **Retreat** (beyond the paper; ``retreat``, on by default): whenever step 1-3 would hold
   the robot on *fresh* data (planning latency, a blocked waypoint, an arm inside the
   inflated robot) and the robot's clearance to the human arms, swept ``retreat_horizon``
   seconds ahead at their observed velocity, is below ``retreat_margin``, it takes one
   tick's joint step that maximises that clearance instead (see retreat.py: only
   to a configuration, through a motion, the checker accepts; within joint position and
   velocity limits). A retreat is not a replanning request; the path is kept and a straight
   connector back to its next waypoint is put in front of it, so the following ticks check
   (and, if it is occupied, replan around) the way back like any other waypoint; when only
   the way back is blocked and the plan's own next m waypoints are free, re-RRT* stands (hold
   or retreat) up to ``rejoin_patience`` ticks for it to clear before it replans; and while
   the next step (of the way back or of the plan) would bring the robot closer to the swept
   arms and within the margin, it stands (hold, or retreat) up to ``approach_stand_limit``
   ticks per move and again after each retreat (speed and separation: an arm coming on
   stops the robot's approach before it is close, not when its goal is taken). Stale data
   never moves the robot: no retreat then. ``MoveResult.retreat_ticks`` counts them.
   The robot also stands this way outside moves: `Executor.stand_by` (the task planner's
   wait after an occupied goal).
5. The move succeeds when the path is used up and the robot is within ``goal_tolerance`` of the
   goal and at rest (``settle_speed``); it fails on timeout (``max_duration`` seconds of robot
   time).

Planning latency is charged in robot time: while planning the robot holds, and after a
planning request it keeps holding (ticking the robot, so the humans keep moving), at least one
tick. ``latency_charge="measured"``: until ``now() >= t_request + planner wall time`` (in a
free-running ROS sim that time has already passed on the sim clock, so nothing extra is
waited). ``"fixed"``: ceil(``fixed_latency`` / control period) ticks per request, which with an
iteration-budget planner makes a run bit-for-bit reproducible (in-process and ROS ``sync``).
A newly planned path is not followed in the tick it was planned in: the next tick re-checks it
against the arms as they are after the charged latency.

Collaborators are injected (see the `CollisionChecker` and `PlanFunction` protocols), so the
executor does not depend on a particular kinematics, collision or planner implementation.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable

import numpy as np
from hrc_domain.panda import Q_MAX, Q_MIN, QD_MAX
from hrc_domain.types import HumanArmsState

from . import kernels
from .arms_view import ArmsView
from .executor_config import (
    LATENCY_CHARGES,
    STRATEGIES,
    ChecksAndClearanceFunction,
    CollisionChecker,
    DistanceFunction,
    EePositionFunction,
    ExecutorConfig,
    MoveResult,
    PlanFunction,
    PlanOutcome,
)
from .move_state import MoveState
from .obstacles import EMPTY
from .retreat import (
    ClearanceFunction,
    choose_retreat,
    clearance_ascent,
    retreat_candidates,
)
from .robot_interface import RobotInterface, SafetySample
from .waypoints import per_tick_waypoints

__all__ = [
    "LATENCY_CHARGES", "STRATEGIES", "CollisionChecker", "Executor", "ExecutorConfig",
    "MoveResult", "PlanOutcome", "per_tick_waypoints",
]

logger = logging.getLogger(__name__)

_TRAIL_LENGTH = 8  # measured configurations kept for retreating along the travelled path
_PARTIAL_STEPS = (0.5, 0.25)  # shorter copies of every retreat candidate (retreat.py)
_TRAIL_GAP = 0.2  # rad; a kept trail farther than this from the robot is another episode's
# Calls of at most this many configurations share a per-observation memo of the swept
# clearance (the approach, slow-down and retreat checks of one tick ask for the same ones).
_EVASION_MEMO_ROWS = 2
# The rows of `_motion_configs` (goal first) holding the robot's configuration and the next
# waypoint: the evasion rules' configurations, whose clearance the tick checks compute too.
_NOW_AND_NEXT = slice(1, 3)


class Executor:
    """Executes joint-space moves with re-RRT* or the fixed-k replanner.

    Args:
        robot: the robot (in-process World or ROS).
        checker: the collision model (Collision_Check) shared with the planner.
        plan: planning function; plans against the checker's current obstacles.
        ee_position: forward kinematics of the end-effector (for the path length).
        config: executor parameters.
        distance: robot-human separation of a configuration; used for `min_distance` and
            `contacts` only when the robot cannot measure them (`tick_safety()` is None).
        should_stop: polled every tick; True aborts the move (action cancel).
        clearance: batched robot-human clearance ((N, 7) configurations, HumanObstacles) ->
            (N,) metres against those obstacles, for the evasion rules (see retreat.py);
            without it no retreat happens.
        lift: (7,) configuration -> (L, 7) joint directions raising the hand, extra retreat
            candidates (retreat.py); None: none.
        grasp_jacobian: (7,) configuration -> (grasp point (3,), its (3, 7) position
            Jacobian), for the retreat's ``sweep_height`` rule; None: no such rule.
        checks_and_clearance: ``checker.configs_valid`` and ``clearance`` in one call (one
            forward kinematics; the same answers as the two calls); None: two calls.
    """

    def __init__(
        self,
        robot: RobotInterface,
        checker: CollisionChecker,
        plan: PlanFunction,
        ee_position: EePositionFunction,
        config: ExecutorConfig | None = None,
        distance: DistanceFunction | None = None,
        should_stop: Callable[[], bool] | None = None,
        clearance: ClearanceFunction | None = None,
        lift: Callable[[np.ndarray], np.ndarray] | None = None,
        grasp_jacobian: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None,
        checks_and_clearance: ChecksAndClearanceFunction | None = None,
    ) -> None:
        self.robot = robot
        self.checker = checker
        self.plan = plan
        self.ee_position = ee_position
        self.config = config or ExecutorConfig()
        self.distance = distance
        self.should_stop = should_stop or (lambda: False)
        self.clearance = clearance
        self.lift = lift
        self.grasp_jacobian = grasp_jacobian
        self.checks_and_clearance = checks_and_clearance if clearance is not None else None
        self.max_step = QD_MAX * self.config.speed_scale * robot.control_period
        self.retreat_step = QD_MAX * self.config.retreat_speed_scale * robot.control_period
        # Called after every tick with the current (K, 7) remaining path (for visualisation).
        self.on_path: Callable[[np.ndarray], None] | None = None
        # Observed, predicted and swept arms, passed to the checks as arguments.
        self._view = ArmsView(robot.control_period, self.config.max_human_speed,
                              self.config.predict_arms, self._horizon_ticks())
        self._trail: list[np.ndarray] = []  # the last move's travelled trail, oldest first
        self._evasion_memo: dict[bytes, float] = {}  # configuration -> swept clearance

    # ------------------------------------------------------------------ one move
    def move_to(self, q_goal: np.ndarray) -> MoveResult:
        """Drive the robot to the (7,) goal configuration (radians). Never raises on failure."""
        q_goal = np.asarray(q_goal, dtype=float).reshape(7)
        cfg = self.config
        state = self._new_state(q_goal)
        self.robot.forget_command()
        # Without human arms an invalid goal is the table's or the bin's fault, not a human's.
        self._view.clear()
        self.checker.set_obstacles(HumanArmsState(self.robot.now(), ()))
        if not self._config_valid(q_goal):
            return self._finish(state, False, False,
                                "goal configuration collides with the table or the bin")
        while True:
            if self.should_stop():
                return self._finish(state, False, False, "cancelled")
            if self.robot.now() - state.t_start > cfg.max_duration:
                return self._finish(state, False, False, f"timeout after {cfg.max_duration:.1f} s")
            arms = self.robot.human_arms()
            # abs(): an observation "from the future" (a clock that restarted) is no better.
            if arms is None or abs(self.robot.now() - arms.stamp) > cfg.max_obstacle_age:
                state.stale_ticks += 1
                self._hold_tick(state, fresh=False)
                continue
            self._observe_arms(arms)
            window = (state.path[: cfg.lookahead] if cfg.strategy == "re-rrt"
                      and state.path is not None and len(state.path) else None)
            goal_free, own_free, window_free = self._tick_checks(q_goal, window)
            if not goal_free:
                self.robot.hold()
                return self._finish(state, False, True, "goal occupied by a human arm")
            if self._checks_own_path() and not own_free:
                # A human arm reached into the (inflated) robot: no plan can start here and
                # moving is unsafe, so hold until it withdraws (not a replanning request).
                self._hold_tick(state, fresh=True)
                continue
            if state.path is None:
                self._request_plan(state, q_goal, counts_as_replan=False)
                continue
            if len(state.path) == 0:
                if self._converged(q_goal, state):
                    return self._finish(state, True, False, "reached")
                if state.settle_ticks >= cfg.settle_ticks:
                    return self._finish(
                        state, False, False, "did not converge to the goal configuration"
                    )
                q_now = self.robot.joint_positions()
                if np.any(np.abs(q_goal - q_now) > self.max_step):
                    # Far from the goal (a lagging or displaced robot): a one-tick jump there
                    # would exceed the speed limit unchecked; go there as a path instead.
                    state.path = per_tick_waypoints(
                        np.vstack([np.clip(q_now, Q_MIN, Q_MAX), q_goal]), self.max_step)
                    continue
                if self._checks_own_path() and not self._motion_free(q_goal[None]):
                    self._hold_tick(state, fresh=True)
                    continue
                # The goal and the step there are free: keep sending it until it settles.
                state.settle_ticks += 1
                self.robot.send(q_goal)
                self._tick(state)
                continue
            if self._stands_before_approaching(state):
                self._hold_tick(state, fresh=True)
                continue
            if cfg.strategy == "re-rrt":
                if not window_free:
                    if self._waiting_to_rejoin(state):
                        self._hold_tick(state, fresh=True)
                        continue
                    self._request_plan(state, q_goal, counts_as_replan=True)
                    continue
            else:
                if state.ticks_since_plan >= cfg.replan_period:
                    self._request_plan(state, q_goal, counts_as_replan=True)
                    continue
                if cfg.fixed_k_checks and not self._motion_free(state.path[:1]):
                    self._hold_tick(state, fresh=True)
                    continue
            self._follow_tick(state)

    def _new_state(self, q_goal: np.ndarray) -> MoveState:
        """Fresh book-keeping; the travelled trail carries over from the last move or stand-by
        (a retreat after a move may retrace it) unless the robot is no longer at its end."""
        state = MoveState(self.robot, self.ee_position, q_goal,
                           np.random.default_rng(self.config.retreat_seed))
        trail = self._trail
        if trail and np.max(np.abs(trail[-1] - self.robot.joint_positions())) <= _TRAIL_GAP:
            state.trail = list(trail)
        return state

    def _checks_own_path(self) -> bool:
        """False only for the paper's blind fixed-k baseline (``fixed_k_checks`` off)."""
        return self.config.strategy == "re-rrt" or self.config.fixed_k_checks

    def _motion_free(self, window: np.ndarray) -> bool:
        """Collision_Check of the (K, 7) upcoming waypoints and of the motion through them
        from the current state, sampled every `check_resolution` rad (one batched call)."""
        return bool(np.all(self._configs_valid(self._motion_configs(
            self.robot.joint_positions(), window))))

    def _motion_configs(self, q_now: np.ndarray, window: np.ndarray,
                        q_goal: np.ndarray | None = None) -> np.ndarray:
        """The configurations `_motion_free` checks: the (K, 7) waypoints, then the motion
        through them from ``q_now`` sampled every `check_resolution` rad; with ``q_goal``,
        the goal and ``q_now`` before them (`_tick_checks`). One compiled call
        (kernels.motion_rows)."""
        resolution = np.full(7, self.config.check_resolution)
        rows, samples = kernels.motion_rows(q_goal, q_now, window, resolution)
        if samples < 0:  # a non-finite motion: the general path raises numpy's error
            between = per_tick_waypoints(np.vstack([q_now, window]), resolution)
            head = [] if q_goal is None else [q_goal[None], q_now[None]]
            rows = np.vstack([*head, window, between])
        return rows

    def _tick_checks(self, q_goal: np.ndarray, window: np.ndarray | None
                     ) -> tuple[bool, bool, bool | None]:
        """Collision_Check of the goal, of the robot's own configuration and (``window``
        given) `_motion_free` of the window, in one batched call: the answers of
        `_config_valid` twice and `_motion_free` (a row's answer does not depend on the
        others). None for the window when none is given."""
        q_now = self.robot.joint_positions()
        if window is None:
            valid = self._configs_valid(np.array((q_goal, q_now)))
            return bool(valid[0]), bool(valid[1]), None
        rows = self._motion_configs(q_now, window, q_goal)
        if self.checks_and_clearance is None:
            valid = self._configs_valid(rows)
        else:
            # The evasion rules ask next for the swept clearance of q_now and the next
            # waypoint: from the same forward kinematics, into their memo.
            valid, ahead = self.checks_and_clearance(rows, self._view.checked, _NOW_AND_NEXT,
                                                     self._view.ahead)
            memo = self._evasion_memo
            for row, value in zip(rows[_NOW_AND_NEXT], ahead.tolist(), strict=True):
                memo.setdefault(row.tobytes(), value)
        return bool(valid[0]), bool(valid[1]), bool(valid[2:].all())

    def _config_valid(self, q: np.ndarray) -> bool:
        """Collision_Check of the (7,) configuration against this tick's checked arms."""
        return bool(self.checker.config_valid(q, self._view.checked))

    def _configs_valid(self, qs: np.ndarray) -> np.ndarray:
        """(N,) Collision_Check of (N, 7) configurations against this tick's checked arms."""
        return self.checker.configs_valid(qs, self._view.checked)

    def _clearance_now(self, qs: np.ndarray) -> np.ndarray:
        """(N,) clearance of (N, 7) configurations to this tick's checked arms."""
        return self.clearance(qs, self._view.checked)

    # ------------------------------------------------------------------ standing by
    def stand_by(self, duration: float) -> MoveResult:
        """Stand still for ``duration`` robot seconds (rounded up to whole ticks) between moves.

        The one hold primitive of every standing-still path outside a move (the task planner's
        wait after an occupied goal, gripper actions): each tick it holds, or, on fresh arm
        data with the clearance below ``retreat_margin``, takes a retreat step (module doc,
        step 4); stale or missing data holds. Returns a MoveResult (success unless cancelled;
        no replans, no plan) with the ticks, retreat ticks, contacts and separation seen.
        """
        if not (math.isfinite(duration) and duration >= 0.0):
            raise ValueError(f"stand-by duration must be finite and >= 0 s, got {duration}")
        q_now = self.robot.joint_positions()
        state = self._new_state(q_now)
        ticks = math.ceil(duration / self.robot.control_period - 1e-9)
        for _ in range(ticks):
            if self.should_stop():
                return self._finish(state, False, False, "cancelled")
            self._stand_tick(state)
        return self._finish(state, True, False, "stood by")

    def come_to_rest(self) -> MoveResult:
        """Stand (hold, or retreat as in `stand_by`) until the robot is at rest
        (``settle_speed``), at most ``settle_ticks`` ticks: what comes before letting go of a
        block after a failed move, which can end with the robot at speed. The MoveResult's
        success says whether it came to rest."""
        state = self._new_state(self.robot.joint_positions())
        for tick in range(self.config.settle_ticks + 1):
            if len(state.trail) >= 2 and self._at_rest(state):  # a measured rest
                return self._finish(state, True, False, "at rest")
            if tick == self.config.settle_ticks:
                break
            if self.should_stop():
                return self._finish(state, False, False, "cancelled")
            self._stand_tick(state)
        return self._finish(state, False, False, "still moving")

    # ------------------------------------------------------------------ tick kinds
    def _waiting_to_rejoin(self, state: MoveState) -> bool:
        """Off the plan after a retreat (a connector leads back): stand for up to
        ``rejoin_patience`` ticks for the way back to clear instead of replanning at once,
        as a robot that had held still would wait while the arm is inside it."""
        if state.connector == 0 or state.rejoin_wait >= self.config.rejoin_patience:
            return False
        state.rejoin_wait += 1
        return True

    def _stands_before_approaching(self, state: MoveState) -> bool:
        """The next step (of the plan, or of the way back after a retreat) would bring the
        robot closer to the arms swept ``retreat_horizon`` ahead, and within
        ``retreat_margin`` of them: stand (hold, or retreat) instead, up to
        ``approach_stand_limit`` ticks per move and again after each retreat. Stepping
        towards an arm that comes on leaves the robot too little room to get away once its
        goal is taken, on the plan and on the way back after a retreat (the safety-study
        episodes behind it: docs/safety.md, "Where each rule comes from")."""
        if (not self._checks_own_path() or self.clearance is None
                or state.approach_stand >= self.config.approach_stand_limit):
            return False
        now, step = self._evasion_clearance(
            np.vstack([self.robot.joint_positions(), state.path[0]]))
        if step >= self.config.retreat_margin or step >= now:
            return False
        state.approach_stand += 1
        return True

    def _follow_tick(self, state: MoveState) -> None:
        state.rejoin_wait = 0
        state.ticks_since_plan += 1
        q_now = np.clip(self.robot.joint_positions(), Q_MIN, Q_MAX)
        if self._slows_near_arms(q_now, state.path[0]):
            # Speed and separation: near the arms' sweep the robot covers only part of the
            # way to the next waypoint this tick (on the checked motion there), so a fast
            # approach cannot overshoot a waypoint into an arm.
            self.robot.send(q_now + self.config.slow_fraction * (state.path[0] - q_now))
            self._tick(state)
            return
        self.robot.send(state.path[0])
        state.path = state.path[1:]
        state.connector = max(0, state.connector - 1)
        self._tick(state)

    def _slows_near_arms(self, q_now: np.ndarray, waypoint: np.ndarray) -> bool:
        """The next waypoint is closer than ``slow_distance`` to the arms swept
        ``retreat_horizon`` ahead and more than half a step away (ISO/TS 15066-style speed
        and separation monitoring, beyond the paper)."""
        cfg = self.config
        if (cfg.slow_fraction >= 1.0 or self.clearance is None or not self._checks_own_path()
                or np.max(np.abs(waypoint - q_now) / self.max_step) <= 0.5):
            return False
        return float(self._evasion_clearance(waypoint[None])[0]) < cfg.slow_distance

    def _hold_tick(self, state: MoveState, fresh: bool) -> None:
        """Hold for one tick, or retreat instead when ``fresh`` (the checker holds this
        tick's arms, not stale ones) and an arm is closer than ``retreat_margin``."""
        if fresh and self._retreat_tick(state):
            return
        self.robot.hold()
        state.hold_ticks += 1
        self._tick(state)

    def _stand_tick(self, state: MoveState) -> None:
        """One tick of standing still with nothing to follow (planning latency, stand-by):
        observe the arms; hold, or retreat when they are fresh and closer than the margin."""
        arms = self.robot.human_arms()
        fresh = arms is not None and (
            abs(self.robot.now() - arms.stamp) <= self.config.max_obstacle_age
        )
        if fresh:
            self._observe_arms(arms)
        else:
            state.stale_ticks += 1
        self._hold_tick(state, fresh=fresh)

    def _observe_arms(self, arms: HumanArmsState) -> None:
        """Take a fresh observation: the checks see it, plus (``predict_arms``) the arms as
        they will be one tick later (arm_prediction.py); the evasion rules see the arms
        swept over `retreat_horizon` (arms_view.py)."""
        self._view.observe(arms)
        self._evasion_memo = {}
        # The planner plans against the collision model's own obstacles.
        self.checker.set_obstacles(self._view.checked)

    def _horizon_ticks(self) -> int:
        """Control ticks in ``retreat_horizon`` (at least one)."""
        return max(1, round(self.config.retreat_horizon / self.robot.control_period))

    def _evasion_clearance(self, qs: np.ndarray) -> np.ndarray:
        """(N,) clearance of (N, 7) configurations to the arms swept ``retreat_horizon``
        ahead (what the retreat triggers on and maximises). Small calls go through a memo
        that each new observation clears (the checker's state, held block included, does
        not change between observations within a tick)."""
        qs = np.asarray(qs, dtype=float).reshape(-1, 7)
        if len(qs) > _EVASION_MEMO_ROWS:
            return self._swept_clearance(qs)
        memo = self._evasion_memo
        keys = [row.tobytes() for row in qs]
        missing = [i for i, key in enumerate(keys) if key not in memo]
        if missing:
            for i, value in zip(missing, self._swept_clearance(qs[missing]), strict=True):
                memo[keys[i]] = float(value)
        return np.array([memo[key] for key in keys])

    def _swept_clearance(self, qs: np.ndarray) -> np.ndarray:
        """`_evasion_clearance` computed (no memo)."""
        return self.clearance(qs, self._view.ahead)

    def _timed_clearance(self, qs: np.ndarray) -> np.ndarray:
        """(K, N) clearance of (K, N, 7) configurations, row k against the arms predicted
        k + 1 control ticks ahead (`ArmsView.after`; the observed arms without a velocity)."""
        result = np.empty(qs.shape[:2])
        for k, row in enumerate(qs):
            result[k] = self.clearance(row, self._view.after(k + 1))
        return result

    def _static_valid(self, qs: np.ndarray) -> np.ndarray:
        """(N,) validity of (N, 7) configurations against the table and the bin only."""
        return np.asarray(self.checker.configs_valid(qs, EMPTY), dtype=bool)

    def _touch_free(self, qs: np.ndarray) -> np.ndarray:
        """(N,) configurations free of the table and the bin and not touching the arms the
        checker holds (clearance > 0 without the inflation)."""
        return self._static_valid(qs) & (np.asarray(self._clearance_now(qs), dtype=float) > 0.0)

    def _rising_steps(self, q_now: np.ndarray, steps: np.ndarray) -> np.ndarray | None:
        """(C,) bool: the retreat steps that do not sweep along the table, or None where
        any step does (grasp point at or above ``sweep_height``): those raising the grasp
        point (to first order) at least as much as they move it sideways (config doc)."""
        if self.grasp_jacobian is None:
            return None
        point, linear = self.grasp_jacobian(q_now)
        if point[2] >= self.config.sweep_height:
            return None
        motion = steps @ linear.T  # (C, 3) grasp-point displacement, metres
        rise = motion[:, 2]
        return (rise > 0.0) & (np.hypot(motion[:, 0], motion[:, 1]) <= rise)

    def _retreat_tick(self, state: MoveState) -> bool:
        """One retreat step (module doc, step 4) if needed and possible; False: hold."""
        cfg = self.config
        if not cfg.retreat or self.clearance is None:
            return False
        q_now = self.robot.joint_positions()
        if float(self._evasion_clearance(q_now[None])[0]) >= cfg.retreat_margin:
            return False
        steps = retreat_candidates(q_now, self.retreat_step, state.rng,
                                   cfg.retreat_random_candidates, np.array(state.trail[:-1]),
                                   ascent=clearance_ascent(q_now, self._evasion_clearance),
                                   partial_steps=_PARTIAL_STEPS,
                                   lift=None if self.lift is None else self.lift(q_now))
        # From a rejected start (an arm inside the inflated robot) only the target must be
        # accepted; the way there only has to avoid the table and the bin (retreat.py).
        escape = not self._config_valid(q_now)
        drift = q_now - state.trail[-2] if len(state.trail) >= 2 else None
        # Directions are judged by where they lead over the evasion horizon, in time (the
        # robot k ticks on against the arms k ticks on); the one-tick motion against the
        # arms the checker holds.
        lead = dict(drift=drift, extend_ticks=self._horizon_ticks(),
                    extend_valid=self._static_valid, timed_clearance=self._timed_clearance,
                    accel=self.retreat_step)
        # Near the table a rising step is preferred when it keeps ``sweep_clearance`` over
        # the horizon (it spares the blocks there); otherwise the best step of all.
        target, _ = choose_retreat(q_now, steps, self._configs_valid,
                                   self._clearance_now, cfg.check_resolution,
                                   way_valid=self._static_valid if escape else None,
                                   preferred=self._rising_steps(q_now, steps),
                                   good_enough=cfg.sweep_clearance, **lead)
        if target is None and escape:
            # No step leaves the inflated band within a tick. Every option, holding included,
            # then commands a configuration the inflated checker rejects; take the one that
            # does not touch the arms (no inflation) and gains the most clearance (retreat.py).
            target, _ = choose_retreat(q_now, steps, self._touch_free, self._clearance_now,
                                       cfg.check_resolution, way_valid=self._static_valid,
                                       **lead)
        if target is None:
            return False
        self.robot.send(target)
        state.retreat_ticks += 1
        if state.path is not None:
            # Keep the plan; put a straight way back to its next waypoint in front of it.
            resume = state.path[state.connector:]
            if len(resume) == 0:  # converging at the goal: head back to it
                resume = state.q_goal[None]
            connector = per_tick_waypoints(np.vstack([target, resume[0]]), self.max_step)[:-1]
            state.path = np.vstack([connector, resume])
            state.connector = len(connector)
            state.approach_stand = 0
        self._tick(state)
        return True

    def _tick(self, state: MoveState) -> None:
        self.robot.tick()
        state.ticks += 1
        q = self.robot.joint_positions()
        ee = np.asarray(self.ee_position(q), dtype=float)
        step = ee - state.ee_last
        state.ee_length += math.sqrt(step.dot(step))  # = np.linalg.norm(step), bit for bit
        state.ee_last = ee
        state.trail = self._trail = (state.trail + [q])[-_TRAIL_LENGTH:]
        sample = self.robot.tick_safety()
        if sample is None and self.distance is not None:
            separation = float(self.distance(q))
            sample = SafetySample(separation, separation <= 0.0)
        if sample is not None:
            state.min_distance = min(state.min_distance, sample.min_distance)
            # A contact event is a tick in contact after a contact-free one.
            state.contacts += int(sample.in_contact and not state.in_contact)
            state.in_contact = sample.in_contact
        if self.on_path is not None and state.path is not None:
            self.on_path(state.path)

    def _converged(self, q_goal: np.ndarray, state: MoveState) -> bool:
        error = np.max(np.abs(self.robot.joint_positions() - q_goal))
        return bool(error <= self.config.goal_tolerance) and self._at_rest(state)

    def _at_rest(self, state: MoveState) -> bool:
        """No joint moved faster than ``settle_speed`` over the last tick (the trail's last
        two configurations; a robot with no trail has not moved under this executor)."""
        if len(state.trail) < 2:
            return True
        step = np.max(np.abs(state.trail[-1] - state.trail[-2]))
        return bool(step <= self.config.settle_speed * self.robot.control_period)

    # ------------------------------------------------------------------ planning
    def _request_plan(self, state: MoveState, q_goal: np.ndarray, counts_as_replan: bool) -> None:
        """Plan from the current state while holding; charge the latency in robot time."""
        self.robot.hold()
        t_request = self.robot.now()
        state.plan_requests += 1
        state.replans += int(counts_as_replan)
        state.ticks_since_plan = 0
        q_now = self.robot.joint_positions()
        wall_start = time.perf_counter()
        outcome = self.plan(q_now, q_goal)
        wall = time.perf_counter() - wall_start
        if outcome.success and len(outcome.path) >= 2:
            path = np.asarray(outcome.path, dtype=float)
            # The planner starts at q_now; waypoint 0 is the current state, not a target. A
            # measured state just past a joint limit is interpolated from the limit, so no
            # waypoint lies beyond it (the controller rejects such targets: a fault).
            state.path = per_tick_waypoints(np.vstack([np.clip(q_now, Q_MIN, Q_MAX), path[1:]]),
                                            self.max_step)
            state.connector = 0
        else:
            state.planning_failures += 1
            logger.debug("planning failed: %s", outcome.message)
        # At least one tick always passes, so a failing planner cannot spin without time moving.
        if self.config.latency_charge == "fixed":
            # A tick count, not a clock comparison: identical in-process and over ROS, whose
            # stamps are rounded to nanoseconds.
            period = self.robot.control_period
            ticks = max(1, math.ceil(self.config.fixed_latency / period - 1e-6))
            for _ in range(ticks):
                self._stand_tick(state)
        else:
            # Measured: hold until the planner's wall time has passed on the robot clock (a
            # free-running sim already advanced while we planned).
            self._stand_tick(state)
            while self.robot.now() < t_request + wall - 1e-9:
                self._stand_tick(state)

    def _finish(
        self, state: MoveState, success: bool, goal_collision: bool, message: str
    ) -> MoveResult:
        return MoveResult(
            success=success,
            goal_collision=goal_collision,
            replans=state.replans,
            plan_requests=state.plan_requests,
            planning_failures=state.planning_failures,
            ee_path_length=state.ee_length,
            duration=self.robot.now() - state.t_start,
            min_distance=state.min_distance,
            contacts=state.contacts,
            ticks=state.ticks,
            hold_ticks=state.hold_ticks,
            stale_ticks=state.stale_ticks,
            message=message,
            retreat_ticks=state.retreat_ticks,
        )
