"""OMPL planner over the collision model: detours around an arm, explicit failures,
determinism with an iteration budget, and time parametrisation within velocity limits."""

from __future__ import annotations

import numpy as np
import pytest
from hrc_domain.panda import Q_HOME, Q_MAX, Q_MIN, QD_MAX, within_limits
from hrc_domain.scene import default_cell
from hrc_motion.core.collision import CollisionModel
from hrc_motion.core.kinematics import solve_grasp_ik
from hrc_motion.core.planner import PLANNERS, Plan, Planner, PlannerConfig, time_parametrize
from hrc_sim.core.arms import arms_state

SCENE = default_cell()


def grasp_q(position, yaw=0.0) -> np.ndarray:
    result = solve_grasp_ik(position, yaw=yaw)
    assert result.success, result.message
    return result.q


@pytest.fixture(scope="module")
def blocked_scene():
    """Start left, goal right over the table, the left hand right between them."""
    model = CollisionModel(SCENE)
    model.set_human_arms(arms_state(np.array([[0.45, 0.0], [0.65, 0.3]]), SCENE, stamp=0.0))
    start = grasp_q((0.45, -0.3, 0.1))
    goal = grasp_q((0.45, 0.3, 0.1))
    assert not model.in_collision(start) and not model.in_collision(goal)
    assert not model.edge_valid(start, goal, resolution=0.02)  # the arm is in the way
    return model, start, goal


def assert_valid_path(model: CollisionModel, plan: Plan, start, goal) -> None:
    assert plan.success and plan.solved and plan.message == ""
    assert plan.path.shape[1] == 7 and len(plan.path) >= 2
    np.testing.assert_allclose(plan.path[0], start, atol=2e-3)
    np.testing.assert_allclose(plan.path[-1], goal, atol=2e-3)
    assert all(within_limits(q) for q in plan.path)
    for a, b in zip(plan.path[:-1], plan.path[1:]):
        assert model.edge_valid(a, b, resolution=0.005)
        fractions = np.linspace(0.0, 1.0, 50)[:, None]
        assert not model.path_self_collision(a + fractions * (b - a)).any()
    assert plan.cost == pytest.approx(np.linalg.norm(np.diff(plan.path, axis=0), axis=1).sum())


@pytest.mark.parametrize("name", list(PLANNERS))
def test_every_planner_finds_a_path_around_the_arm(blocked_scene, name):
    model, start, goal = blocked_scene
    plan = Planner(model, PlannerConfig(planner=name, iterations=4000, seed=3)).plan(start, goal)
    assert_valid_path(model, plan, start, goal)
    assert plan.planner == name
    assert len(plan.path) >= 3  # a detour, not the blocked straight line


def test_default_planner_with_time_budget(blocked_scene):
    model, start, goal = blocked_scene
    plan = Planner(model, PlannerConfig(time_limit=5.0)).plan(start, goal)
    assert_valid_path(model, plan, start, goal)


@pytest.mark.parametrize("name", ["RRTstar", "BITstar", "RRTConnect"])
def test_iteration_budget_and_seed_make_plans_repeatable(blocked_scene, name):
    model, start, goal = blocked_scene
    config = PlannerConfig(planner=name, iterations=3000, seed=11)
    first = Planner(model, config).plan(start, goal)
    second = Planner(model, config).plan(start, goal)
    assert first.success
    np.testing.assert_array_equal(first.path, second.path)


def test_optimising_for_the_budget_is_no_worse_than_the_first_solution(blocked_scene):
    model, start, goal = blocked_scene
    common = dict(planner="RRTstar", iterations=1500, seed=5, simplify=False)
    first = Planner(model, PlannerConfig(stop_at_first=True, **common)).plan(start, goal)
    optimised = Planner(model, PlannerConfig(stop_at_first=False, **common)).plan(start, goal)
    assert first.success and optimised.success
    assert first.iterations < optimised.iterations == 1501
    assert optimised.cost <= first.cost + 1e-9


def test_the_local_box_spans_start_and_goal_and_the_fallback_is_everything(blocked_scene):
    model, start, goal = blocked_scene
    planner = Planner(model, PlannerConfig(local_padding=0.3, local_share=0.4))
    (low, high, share), (full_low, full_high, full_share) = planner._stages(start, goal)
    np.testing.assert_allclose(low, np.maximum(np.minimum(start, goal) - 0.3, planner.low))
    np.testing.assert_allclose(high, np.minimum(np.maximum(start, goal) + 0.3, planner.high))
    assert (share, full_share) == (0.4, 1.0)
    np.testing.assert_array_equal(full_low, planner.low)
    np.testing.assert_array_equal(full_high, planner.high)
    assert len(Planner(model, PlannerConfig(local_padding=None))._stages(start, goal)) == 1


def test_a_too_small_local_box_falls_back_to_the_whole_space(blocked_scene):
    model, start, goal = blocked_scene
    config = PlannerConfig(planner="RRTConnect", iterations=4000, local_padding=0.005, seed=4)
    plan = Planner(model, config).plan(start, goal)
    assert_valid_path(model, plan, start, goal)
    assert plan.iterations > 2000  # the local stage used its share and failed


def test_a_start_just_past_a_limit_is_clipped_and_planned_from():
    model = CollisionModel(SCENE)
    start = grasp_q((0.45, -0.2, 0.2))
    start[0] = Q_MAX[0] + 0.01  # a measured state a little past the official limit
    plan = Planner(model).plan(start, grasp_q((0.5, 0.2, 0.2)))
    assert plan.success
    assert within_limits(plan.path[0]) and plan.path[0][0] == pytest.approx(Q_MAX[0], abs=2e-3)


def test_free_straight_line_needs_no_sampling():
    model = CollisionModel(SCENE)
    start, goal = grasp_q((0.45, -0.2, 0.2)), grasp_q((0.5, 0.2, 0.2))
    plan = Planner(model).plan(start, goal)
    assert plan.success and len(plan.path) == 2 and plan.iterations == 0


def test_no_solution_within_the_budget_is_an_explicit_result(blocked_scene):
    model, start, goal = blocked_scene
    plan = Planner(model, PlannerConfig(planner="RRTstar", iterations=1)).plan(start, goal)
    assert not plan.success and not plan.solved
    assert plan.path.shape == (0, 7)
    assert "no solution" in plan.message


@pytest.mark.parametrize(
    "start,goal,expected",
    [
        ("in_arm", "free", "start configuration is in collision"),
        ("free", "in_arm", "goal configuration is in collision"),
        ("nan", "free", "start must be 7 finite joint angles"),
        ("free", "short", "goal must be 7 finite joint angles"),
        ("free", "beyond", "goal is outside the joint limits"),
        ("beyond", "free", "start is outside the joint limits"),
    ],
)
def test_bad_endpoints_fail_without_planning(blocked_scene, start, goal, expected):
    model, free, _ = blocked_scene
    cases = {
        "free": free,
        "in_arm": grasp_q((0.45, 0.0, 0.1)),
        "nan": np.full(7, np.nan),
        "short": np.zeros(6),
        "beyond": np.array(Q_MAX) + 0.5,
    }
    plan = Planner(model).plan(cases[start], cases[goal])
    assert not plan.success
    assert plan.message == expected


@pytest.mark.parametrize(
    "kwargs",
    [
        {"planner": "PRM*"},
        {"time_limit": 0.0},
        {"iterations": 0},
        {"seed": 0},
        {"resolution": 0.0},
        {"resolution": 1.0},
        {"goal_bias": 1.5},
        {"clearance_margin": -0.01},
        {"local_padding": 0.0},
        {"local_share": 1.0},
    ],
)
def test_bad_planner_configuration_is_rejected(kwargs):
    with pytest.raises(ValueError):
        PlannerConfig(**kwargs)


def test_edges_are_checked_in_batches():
    class CountingChecker:
        """The real model, counting how it is called."""

        def __init__(self, model):
            self.model, self.single, self.batched, self.configurations = model, 0, 0, 0

        def in_collision(self, q, margin=0.0):
            self.single += 1
            return self.model.in_collision(q, margin)

        def path_in_collision(self, qs, margin=0.0, self_collision=False):
            self.batched += 1
            self.configurations += len(qs)
            return self.model.path_in_collision(qs, margin, self_collision)

        def path_self_collision(self, qs):
            return self.model.path_self_collision(qs)

    model = CollisionModel(SCENE)
    model.set_human_arms(arms_state(np.array([[0.45, 0.0], [0.65, 0.3]]), SCENE, stamp=0.0))
    counting = CountingChecker(model)
    config = PlannerConfig(planner="RRTConnect", iterations=2000, seed=2)
    plan = Planner(counting, config).plan(grasp_q((0.45, -0.3, 0.1)), grasp_q((0.45, 0.3, 0.1)))
    assert plan.success
    assert counting.batched > 0
    assert counting.configurations / counting.batched > 2  # whole edges, not single states


def test_time_parametrisation_respects_velocity_limits():
    rng = np.random.default_rng(0)
    path = np.clip(Q_HOME + rng.normal(0, 0.4, (6, 7)), Q_MIN, Q_MAX)
    for scale in (1.0, 0.5):
        times = time_parametrize(path, QD_MAX, speed_scale=scale)
        assert times.shape == (6,) and times[0] == 0.0
        assert np.all(np.diff(times) > 0)
        speeds = np.abs(np.diff(path, axis=0)) / np.diff(times)[:, None]
        assert np.all(speeds <= scale * QD_MAX + 1e-9)
        # every segment runs some joint at its limit (fastest admissible)
        np.testing.assert_allclose((speeds / (scale * QD_MAX)).max(axis=1), 1.0)
    assert time_parametrize(path[:1]).tolist() == [0.0]


@pytest.mark.parametrize("path,scale", [(np.zeros((3, 6)), 1.0), (np.zeros((3, 7)), 0.0)])
def test_time_parametrisation_rejects_bad_input(path, scale):
    with pytest.raises(ValueError):
        time_parametrize(path, speed_scale=scale)
