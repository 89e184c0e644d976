"""Joint-space motion planning with OMPL 2.0 (Python bindings) over the batched collision model.

API
---
``planner = Planner(checker, PlannerConfig(planner="RRTstar", time_limit=0.5))`` where
``checker`` has ``in_collision(q (7,), margin=0.0) -> bool``, ``path_in_collision(qs (N, 7),
margin=0.0, self_collision=False) -> (N,) bool`` and ``path_self_collision(qs) -> (N,) bool``
(``collision.CollisionModel``; it is read at plan time, so update its human arms first).
``planner.plan(start (7,), goal (7,)) -> Plan``:

- ``Plan.success`` (alias ``solved``): an exact, collision-free solution was found;
  ``Plan.path``: (N, 7) radians, N >= 2, from ``start`` to ``goal`` (both clipped 1 mrad
  inside the joint limits), every straight segment checked at ``resolution`` with
  ``clearance_margin`` extra clearance (empty (0, 7) without a solution); ``planning_time``
  wall seconds (including ``simplify_time``, the part spent simplifying); ``cost``
  joint-space length (rad); ``iterations``; ``message`` why it failed ("" on success).
- Start or goal in collision / outside the joint limits / non-finite give an explicit failure
  without planning. A free straight line is returned without sampling (2 vertices).

Planners come from ``PLANNERS`` by name: RRTstar (default, the paper's), InformedRRTstar,
BITstar, RRTConnect. The search first samples only a box around start and goal
(``local_padding``, ``local_share`` of the budget), then the whole joint space.
``stop_at_first=True`` ends an optimising planner at its first solution (objective cost
threshold = inf), else it improves the path for the whole budget. Budget: ``iterations``
(planner-loop iterations; with ``seed`` the result is bit-for-bit repeatable) or, when None,
``time_limit`` wall seconds. Every edge is checked by ``BatchedMotionValidator`` in one
vectorised call, with configurations at most ``resolution`` rad apart per joint.
``simplify=True`` shortcuts the solution (fixed work, deterministic with the seed).

``time_parametrize(path, qd_max=QD_MAX, speed_scale=1.0) -> times (N,)`` gives each vertex
the time of a piecewise-linear motion at the fastest per-segment speed within the limits.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from hrc_domain.panda import Q_MAX, Q_MIN, QD_MAX
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

ou.setLogLevel(ou.LOG_ERROR)  # OMPL's per-plan info/warning lines would flood node logs

PLANNERS = {
    "RRTstar": og.RRTstar,
    "InformedRRTstar": og.InformedRRTstar,
    "BITstar": og.BITstar,
    "RRTConnect": og.RRTConnect,
}
_OPTIMISING = {"RRTstar", "InformedRRTstar", "BITstar"}
# Tree extension step (rad) where OMPL's default (0.2 × space extent ≈ 2.7 rad) plans badly
# with this checker: measured best for the single-tree RRT* variants (bench/planning.py).
DEFAULT_RANGE = {"RRTstar": 0.45, "InformedRRTstar": 0.45}
DOF = 7
LIMIT_MARGIN = 1e-3  # radians kept off the official joint limits
# How far (rad) beyond the official limits a start may be (a measured state next to a limit)
# or a goal (a target solved at a limit); both are clipped inside before planning.
START_LIMIT_TOLERANCE = 0.02
GOAL_LIMIT_TOLERANCE = 1e-3


@dataclass(frozen=True)
class PlannerConfig:
    """Planner settings.

    Attributes:
        planner: a key of PLANNERS.
        time_limit: wall seconds, the budget when ``iterations`` is None.
        iterations: planner-loop iterations (deterministic budget with ``seed``), or None.
        seed: OMPL's random seed (> 0), set before every plan.
        resolution: radians, the largest per-joint step between checked configurations.
        stop_at_first: end optimising planners at their first solution.
        simplify: shortcut the solution afterwards (rope shortcutting + 10 rounds of vertex
            reduction, all edges through the batched validator).
        range: radians, the tree extension step (0 = DEFAULT_RANGE of the planner, else
            OMPL's default).
        goal_bias: probability of sampling the goal (RRT family).
        local_padding: radians; first search only the box spanned by start and goal grown by
            this much per joint (most detours around an arm stay close; a small box makes
            every planner several times faster), then, if that failed, the whole joint
            space. None: the whole space from the start.
        local_share: share of the budget for the local box.
        self_collision: also reject edges where the arm's own link capsules overlap
            (``CollisionModel.path_self_collision``; dropped when start or goal already do).
        clearance_margin: metres of extra clearance from the human primitives demanded of
            the planned path on top of the checker's inflation, so that the executor's own
            checks of the interpolated path stay clear (dropped when start or goal is
            already closer than that).
    """

    planner: str = "RRTstar"
    time_limit: float = 0.5
    iterations: int | None = None
    seed: int = 1
    resolution: float = 0.02
    stop_at_first: bool = True
    simplify: bool = True
    range: float = 0.0
    goal_bias: float = 0.1
    clearance_margin: float = 0.01
    self_collision: bool = True
    local_padding: float | None = 0.3
    local_share: float = 0.5

    def __post_init__(self) -> None:
        if self.planner not in PLANNERS:
            raise ValueError(f"unknown planner {self.planner!r}; choose one of {list(PLANNERS)}")
        if not (np.isfinite(self.time_limit) and self.time_limit > 0):
            raise ValueError(f"time_limit must be > 0 s, got {self.time_limit}")
        if self.iterations is not None and self.iterations < 1:
            raise ValueError(f"iterations must be >= 1 or None, got {self.iterations}")
        if self.seed < 1:
            raise ValueError("seed must be >= 1 (OMPL ignores 0)")
        if not (np.isfinite(self.resolution) and 0 < self.resolution <= 0.5):
            raise ValueError(f"resolution must be in (0, 0.5] rad, got {self.resolution}")
        if self.range < 0 or not 0 <= self.goal_bias <= 1:
            raise ValueError("range must be >= 0 and goal_bias in [0, 1]")
        if self.local_padding is not None and not (
            np.isfinite(self.local_padding) and self.local_padding > 0
        ):
            raise ValueError(f"local_padding must be > 0 rad or None, got {self.local_padding}")
        if not 0 < self.local_share < 1:
            raise ValueError(f"local_share must be in (0, 1), got {self.local_share}")
        if not (np.isfinite(self.clearance_margin) and self.clearance_margin >= 0):
            raise ValueError(f"clearance_margin must be >= 0 m, got {self.clearance_margin}")


@dataclass(frozen=True)
class Plan:
    """Result of one planning request (see the module docstring)."""

    success: bool
    path: np.ndarray = field(default_factory=lambda: np.empty((0, DOF)))
    planning_time: float = 0.0
    simplify_time: float = 0.0
    cost: float = float("inf")
    iterations: int = 0
    message: str = ""
    planner: str = ""

    @property
    def solved(self) -> bool:
        return self.success


def _to_array(state) -> np.ndarray:
    return np.array([state[i] for i in range(DOF)])


class BatchedMotionValidator(ob.MotionValidator):
    """Checks a whole straight edge with one ``path_in_collision`` call.

    The edge is sampled so that no joint moves more than ``resolution`` rad between checked
    configurations; the end state is included, the start state is assumed valid (OMPL
    checks states before it connects them).
    """

    def __init__(
        self,
        si: ob.SpaceInformation,
        checker,
        resolution: float,
        margin: float = 0.0,
        self_collision: bool = False,
    ) -> None:
        super().__init__(si)
        self._checker = checker
        self._resolution = resolution
        self._margin = margin
        self._self_collision = self_collision
        self.edges_checked = 0

    def checkMotion(self, s1, s2) -> bool:  # noqa: N802 (OMPL's name)
        a, b = _to_array(s1), _to_array(s2)
        steps = max(1, int(np.ceil(np.abs(b - a).max() / self._resolution)))
        fractions = np.arange(1, steps + 1)[:, None] / steps
        self.edges_checked += 1
        configurations = a + fractions * (b - a)
        return not self._checker.path_in_collision(
            configurations, self._margin, self._self_collision
        ).any()


class Planner:
    """OMPL joint-space planner for the Panda (see the module docstring).

    Args:
        checker: collision model: ``in_collision(q, margin=0.0) -> bool`` and
            ``path_in_collision(qs, margin=0.0) -> (N,) bool`` (collision.CollisionModel).
        config: PlannerConfig.
    """

    def __init__(self, checker, config: PlannerConfig | None = None) -> None:
        self.checker = checker
        self.config = config or PlannerConfig()
        self.low = np.asarray(Q_MIN) + LIMIT_MARGIN
        self.high = np.asarray(Q_MAX) - LIMIT_MARGIN

    def _check_endpoint(self, name: str, q: np.ndarray, tolerance: float) -> str:
        if q.shape != (DOF,) or not np.all(np.isfinite(q)):
            return f"{name} must be 7 finite joint angles"
        if np.any(q < Q_MIN - tolerance) or np.any(q > Q_MAX + tolerance):
            return f"{name} is outside the joint limits"
        if self.checker.in_collision(q):
            return f"{name} configuration is in collision"
        return ""

    def plan(self, start, goal) -> Plan:
        """Plan a collision-free joint path start→goal (both (7,) radians)."""
        config = self.config
        started = time.perf_counter()
        start = np.asarray(start, dtype=np.float64).reshape(-1)
        goal = np.asarray(goal, dtype=np.float64).reshape(-1)
        for name, q, tolerance in (
            ("start", start, START_LIMIT_TOLERANCE),
            ("goal", goal, GOAL_LIMIT_TOLERANCE),
        ):
            problem = self._check_endpoint(name, q, tolerance)
            if problem:
                return Plan(False, message=problem, planner=config.planner)
        start = np.clip(start, self.low, self.high)
        goal = np.clip(goal, self.low, self.high)
        # The extra clearance only where both ends have it (else no path could leave them).
        margin = config.clearance_margin
        if margin and (
            self.checker.in_collision(start, margin) or self.checker.in_collision(goal, margin)
        ):
            margin = 0.0
        if np.array_equal(start, goal):
            return Plan(
                True,
                np.stack([start, goal]),
                planning_time=time.perf_counter() - started,
                cost=0.0,
                planner=config.planner,
            )
        self_collision = config.self_collision and not (
            self.checker.path_self_collision(np.stack([start, goal])).any()
        )
        if self._edge_free(start, goal, margin, self_collision):  # straight line: no sampling
            path = np.stack([start, goal])
            return Plan(
                True,
                path,
                planning_time=time.perf_counter() - started,
                cost=_length(path),
                planner=config.planner,
            )
        # Re-seeding once sampling has started works (the seed generator is reset, so the
        # planner's samplers created below are repeatable) but OMPL logs an error about it.
        level = ou.getLogLevel()
        ou.setLogLevel(ou.LOG_NONE)
        ou.RNG.setSeed(config.seed)
        ou.setLogLevel(level)
        iterations = [0]
        stages = self._stages(start, goal)
        for low, high, share in stages:
            # ``validator`` stays referenced here while OMPL calls back into it.
            setup, validator = self._setup(start, goal, margin, self_collision, low, high)
            status = self._solve(setup, share, iterations, started)
            solved = bool(status) and setup.haveExactSolutionPath()
            if solved:
                if not config.stop_at_first and share < 1.0:
                    self._solve(setup, 1.0, iterations, started)  # optimise for the rest
                break
        if not solved:
            return Plan(
                False,
                planning_time=time.perf_counter() - started,
                iterations=iterations[0],
                message=f"{config.planner} found no solution within the budget ({status})",
                planner=config.planner,
            )
        path_geometric = setup.getSolutionPath()
        simplify_started = time.perf_counter()
        if config.simplify:
            # Rope shortcutting then random vertex reduction: a fixed amount of work (so
            # repeatable with the seed), and on bench/planning.py's scenes shorter paths in
            # a fifth of the time of OMPL's time-budgeted simplify().
            simplifier = og.PathSimplifier(setup.getSpaceInformation())
            simplifier.ropeShortcutPath(path_geometric)
            simplifier.reduceVertices(path_geometric, 10)
        path = np.array([_to_array(s) for s in path_geometric.getStates()])
        path[0], path[-1] = start, goal
        finished = time.perf_counter()
        return Plan(
            True,
            path,
            planning_time=finished - started,
            simplify_time=finished - simplify_started,
            cost=_length(path),
            iterations=iterations[0],
            planner=config.planner,
        )

    def _stages(self, start: np.ndarray, goal: np.ndarray) -> list:
        """[(low (7,), high (7,), cumulative budget share)]: the local box, then everything."""
        padding = self.config.local_padding
        if padding is None:
            return [(self.low, self.high, 1.0)]
        low = np.maximum(self.low, np.minimum(start, goal) - padding)
        high = np.minimum(self.high, np.maximum(start, goal) + padding)
        return [(low, high, self.config.local_share), (self.low, self.high, 1.0)]

    def _solve(self, setup, share: float, iterations: list, started: float):
        """Run the planner until ``share`` of the whole budget is used (iterations or time)."""
        config = self.config
        if config.iterations is not None:
            limit = int(config.iterations * share)

            def exhausted() -> bool:
                iterations[0] += 1
                return iterations[0] > limit

            return setup.solve(ob.PlannerTerminationCondition(exhausted))
        remaining = started + config.time_limit * share - time.perf_counter()
        return setup.solve(max(remaining, 1e-3))

    def _edge_free(
        self, a: np.ndarray, b: np.ndarray, margin: float, self_collision: bool
    ) -> bool:
        steps = max(1, int(np.ceil(np.abs(b - a).max() / self.config.resolution)))
        fractions = np.arange(1, steps + 1)[:, None] / steps
        configurations = a + fractions * (b - a)
        return not self.checker.path_in_collision(configurations, margin, self_collision).any()

    def _setup(self, start, goal, margin: float, self_collision: bool, low, high):
        """SimpleSetup sampling the box [low, high] (radians), and its motion validator."""
        config = self.config
        space = ob.RealVectorStateSpace(DOF)
        bounds = ob.RealVectorBounds(DOF)
        for i in range(DOF):
            bounds.setLow(i, float(low[i]))
            bounds.setHigh(i, float(high[i]))
        space.setBounds(bounds)
        setup = og.SimpleSetup(space)
        si = setup.getSpaceInformation()
        checker = self.checker
        setup.setStateValidityChecker(
            lambda state: not checker.in_collision(_to_array(state), margin)
        )
        si.setStateValidityCheckingResolution(config.resolution / si.getMaximumExtent())
        validator = BatchedMotionValidator(si, checker, config.resolution, margin, self_collision)
        si.setMotionValidator(validator)
        start_state, goal_state = si.allocState(), si.allocState()
        for i in range(DOF):
            start_state[i] = float(start[i])
            goal_state[i] = float(goal[i])
        setup.setStartAndGoalStates(start_state, goal_state, 1e-6)
        objective = ob.PathLengthOptimizationObjective(si)
        if config.stop_at_first or config.planner not in _OPTIMISING:
            objective.setCostThreshold(ob.Cost(float("inf")))
        setup.setOptimizationObjective(objective)
        planner = PLANNERS[config.planner](si)
        step = config.range or DEFAULT_RANGE.get(config.planner, 0.0)
        if step > 0 and hasattr(planner, "setRange"):
            planner.setRange(step)
        if hasattr(planner, "setGoalBias"):
            planner.setGoalBias(config.goal_bias)
        setup.setPlanner(planner)
        setup.setup()
        return setup, validator


def _length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def time_parametrize(path, qd_max=QD_MAX, speed_scale: float = 1.0) -> np.ndarray:
    """(N,) seconds at each vertex of a (N, 7) path followed piecewise-linearly.

    Each segment takes the shortest time in which no joint exceeds ``speed_scale * qd_max``
    (rad/s) — the speed is constant per segment, starting at t = 0.
    """
    path = np.asarray(path, dtype=np.float64)
    if path.ndim != 2 or path.shape[1] != DOF:
        raise ValueError(f"path must be (N, 7), got {path.shape}")
    if not 0 < speed_scale <= 1:
        raise ValueError(f"speed_scale must be in (0, 1], got {speed_scale}")
    limits = speed_scale * np.asarray(qd_max, dtype=np.float64)
    durations = (np.abs(np.diff(path, axis=0)) / limits).max(axis=1) if len(path) > 1 else []
    return np.concatenate([[0.0], np.cumsum(durations)])
