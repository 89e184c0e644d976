"""Parameters (`ExecutorConfig`), outcome (`MoveResult`) and collaborator protocols
(`CollisionChecker`, `PlanFunction` -> `PlanOutcome`) of the re-RRT* executor.

See executor.py for what the parameters do; all are re-exported there.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from hrc_domain.types import HumanArmsState

from .obstacles import HumanObstacles

STRATEGIES = ("re-rrt", "fixed-k")
LATENCY_CHARGES = ("measured", "fixed")


@dataclass(frozen=True)
class ExecutorConfig:
    """Parameters of the executor (all times in robot seconds).

    Attributes:
        strategy: "re-rrt" (Algorithm 1) or "fixed-k" (replan every `replan_period` ticks).
        lookahead: m, the number of upcoming waypoints checked each tick (>= 1).
        replan_period: k, ticks between two replans of the fixed-k strategy (>= 1).
        max_obstacle_age: human-arm data older than this (s) means hold.
        max_duration: a move that has not reached its goal after this long fails (s).
        goal_tolerance: max |joint error| (rad) at which the goal counts as reached.
        settle_speed: max joint speed (rad/s, over the last tick) at which the robot counts
            as at rest: a goal is reached only at rest, and `Executor.come_to_rest` waits for
            it: a move that ended as the arm passed through its goal would let a block go
            at speed, out of the bin or off the table (docs/safety.md, "Blocks, not only arms").
        settle_ticks: ticks the robot may take to converge once the path is used up.
        speed_scale: fraction of the Panda's joint velocity limits used between waypoints.
        latency_charge: "measured" (planner wall time) or "fixed" (`fixed_latency`).
        fixed_latency: seconds charged per planning request when latency_charge == "fixed".
        check_resolution: radians; the motion through the checked waypoints is also
            checked at this per-joint spacing (waypoints alone could skip past an arm).
        retreat: evade instead of holding when an arm comes closer than `retreat_margin`
            (module doc, step 4); needs a clearance function.
        retreat_margin: metres of robot-human clearance (inflation not subtracted) below
            which a holding robot retreats; keep it above the checker's inflation.
        retreat_horizon: seconds ahead the arms are swept (at their observed velocity) for the
            retreat's trigger and score: the robot evades an arm on its way, not only a near
            one (0: one tick).
        retreat_speed_scale: fraction of the joint velocity limits one retreat step uses.
        retreat_random_candidates: random step directions tried besides the fixed ones.
        retreat_seed: seed of those directions (re-seeded at every move: reproducible).
        sweep_height: grasp-point height (m above the table) below which a retreat prefers
            steps raising the grasp point at least as much as they move it sideways, when
            the best of them keeps ``sweep_clearance`` over the horizon. The checker does
            not model the blocks on the table, and retreats sideways at grasp height sweep
            them across it; a hard rule instead can corner the robot under a descending arm
            (the episodes behind both: docs/safety.md, "Where each rule comes from").
        sweep_clearance: metres of timed clearance (retreat.choose_retreat's score) a rising
            step needs to be preferred; below it the best step of all is taken.
        rejoin_patience: ticks a re-RRT* robot that retreated off its plan stands (hold or
            retreat) while only the way back is blocked, before it replans (0: at once).
        approach_stand_limit: ticks a following robot stands, per move and again after each
            retreat, rather than step towards the arms' sweep within ``retreat_margin``
            (executor.py, step 4); then it follows again.
        slow_distance: metres; a waypoint closer than this to the arms swept
            ``retreat_horizon`` ahead is approached at ``slow_fraction`` of the speed.
        slow_fraction: fraction (0, 1] of the way to such a waypoint covered per tick
            (1: no slowing).
        predict_arms: the checker also holds the arms as they will be one control tick
            later, extrapolated from the two latest observations (arm_prediction.py;
            beyond the paper).
        max_human_speed: m/s, cap of that extrapolation (a jump in the data is not
            extrapolated into a leap).
        fixed_k_checks: fixed-k checks the next waypoint each tick and holds rather than
            send one the checker rejects (default). False: the paper's blind fixed-frequency
            baseline, which follows its path unchecked between replans — for the replanning
            dilemma bench only (it breaks the safety rule; no node exposes it).
    """

    strategy: str = "re-rrt"
    lookahead: int = 10
    replan_period: int = 5
    max_obstacle_age: float = 0.5
    max_duration: float = 20.0
    goal_tolerance: float = 0.01
    settle_ticks: int = 30
    settle_speed: float = 0.05
    speed_scale: float = 0.5
    latency_charge: str = "measured"
    fixed_latency: float = 0.1
    check_resolution: float = 0.02
    retreat: bool = True
    retreat_margin: float = 0.06
    retreat_horizon: float = 0.3
    retreat_speed_scale: float = 1.0
    retreat_random_candidates: int = 16
    retreat_seed: int = 0
    sweep_height: float = 0.10
    sweep_clearance: float = 0.04
    rejoin_patience: int = 0
    approach_stand_limit: int = 30
    slow_distance: float = 0.10
    slow_fraction: float = 0.5
    predict_arms: bool = True
    max_human_speed: float = 1.0
    fixed_k_checks: bool = True

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise ValueError(f"strategy must be one of {STRATEGIES}, got {self.strategy!r}")
        if self.latency_charge not in LATENCY_CHARGES:
            raise ValueError(
                f"latency_charge must be one of {LATENCY_CHARGES}, got {self.latency_charge!r}"
            )
        if int(self.rejoin_patience) != self.rejoin_patience or self.rejoin_patience < 0:
            raise ValueError(f"rejoin_patience must be an integer >= 0, got "
                             f"{self.rejoin_patience}")
        if int(self.approach_stand_limit) != self.approach_stand_limit or (
                self.approach_stand_limit < 0):
            raise ValueError(f"approach_stand_limit must be an integer >= 0, got "
                             f"{self.approach_stand_limit}")
        for name in ("lookahead", "replan_period", "settle_ticks"):
            if int(getattr(self, name)) != getattr(self, name) or getattr(self, name) < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {getattr(self, name)}")
        for name in ("max_obstacle_age", "max_duration", "goal_tolerance", "fixed_latency",
                     "retreat_horizon", "slow_distance", "settle_speed", "sweep_height",
                     "sweep_clearance"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")
        if not (math.isfinite(self.check_resolution) and self.check_resolution > 0.0):
            raise ValueError(f"check_resolution must be > 0 rad, got {self.check_resolution}")
        for name in ("speed_scale", "retreat_speed_scale", "slow_fraction"):
            if not (0.0 < getattr(self, name) <= 1.0):
                raise ValueError(f"{name} must be in (0, 1], got {getattr(self, name)}")
        if not (math.isfinite(self.max_human_speed) and self.max_human_speed > 0.0):
            raise ValueError(f"max_human_speed must be finite and > 0 m/s, got "
                             f"{self.max_human_speed}")
        if not (math.isfinite(self.retreat_margin) and self.retreat_margin >= 0.0):
            raise ValueError(
                f"retreat_margin must be finite and >= 0 m, got {self.retreat_margin}"
            )
        if int(self.retreat_random_candidates) != self.retreat_random_candidates or (
            self.retreat_random_candidates < 0
        ):
            raise ValueError("retreat_random_candidates must be an integer >= 0, got "
                             f"{self.retreat_random_candidates}")


@dataclass(frozen=True)
class MoveResult:
    """Outcome of one `Executor.move_to`.

    Attributes:
        success: the goal configuration was reached.
        goal_collision: failed because the goal configuration was occupied by a human arm.
        replans: replanning requests (the initial plan is not one).
        plan_requests: all planning requests, initial ones included.
        planning_failures: requests that returned no path.
        ee_path_length: end-effector path length over the move, metres (measured states).
        duration: robot time from start to end of the move, seconds.
        min_distance: smallest robot-human separation seen, metres (inf if never measured).
        contacts: robot-human contact events during the move (a tick in contact after a
            contact-free one).
        ticks: control ticks spent.
        hold_ticks: ticks spent holding (planning latency, stale data, blocked waypoint).
        stale_ticks: ticks held because the human-arm data was missing or stale.
        message: short reason ("reached", "goal occupied by a human arm", "timeout ...").
        retreat_ticks: ticks spent retreating from an arm instead of holding (not in
            `hold_ticks`; not replanning requests).
    """

    success: bool
    goal_collision: bool
    replans: int
    plan_requests: int
    planning_failures: int
    ee_path_length: float
    duration: float
    min_distance: float
    contacts: int
    ticks: int
    hold_ticks: int
    stale_ticks: int
    message: str
    retreat_ticks: int = 0


class CollisionChecker(Protocol):
    """The executor's view of the collision model (the paper's Collision_Check)."""

    def set_obstacles(self, arms: HumanArmsState | HumanObstacles) -> None:
        """Replace the human-arm obstacles the checker holds (what the planner plans
        against; inflation is the checker's own setting)."""
        ...

    def config_valid(self, q: np.ndarray, obstacles: HumanObstacles | None = None) -> bool:
        """True when the (7,) configuration touches no obstacle (the human arms of
        ``obstacles``; None: those the checker holds)."""
        ...

    def configs_valid(self, qs: np.ndarray,
                      obstacles: HumanObstacles | None = None) -> np.ndarray:
        """(N,) bool validity of the (N, 7) configurations, one batched call (``obstacles``
        as in `config_valid`); row i is `config_valid` of ``qs[i]`` whatever the other rows
        (the executor checks a tick's configurations in one call)."""
        ...


@dataclass(frozen=True)
class PlanOutcome:
    """What a planning request returns.

    Attributes:
        success: a collision-free path was found.
        path: (N, 7) joint waypoints from the start to the goal, radians (N >= 2), any spacing;
            empty (0, 7) on failure.
        planning_time: wall-clock seconds the planner used.
        message: why planning failed (empty on success).
    """

    success: bool
    path: np.ndarray
    planning_time: float
    message: str = ""


# (start (7,), goal (7,)) -> PlanOutcome; plans against the checker's current obstacles.
PlanFunction = Callable[[np.ndarray, np.ndarray], PlanOutcome]
# (7,) configuration -> (3,) end-effector (grasp point) position, metres, base frame.
EePositionFunction = Callable[[np.ndarray], np.ndarray]
# (7,) configuration -> metres to the nearest human-arm primitive (<= 0: contact).
DistanceFunction = Callable[[np.ndarray], float]
# (qs (N, 7), obstacles, rows, other) -> (the checker's configs_valid(qs, obstacles), the
# clearance function of qs[rows] against other), from one forward kinematics of qs.
ChecksAndClearanceFunction = Callable[
    [np.ndarray, HumanObstacles, slice, HumanObstacles], tuple[np.ndarray, np.ndarray]]
