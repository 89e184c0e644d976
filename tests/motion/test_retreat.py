"""Retreat step selection (retreat.py) against the real collision model."""

from __future__ import annotations

import numpy as np
from hrc_domain.panda import Q_MAX, Q_MIN, QD_MAX
from hrc_domain.scene import default_cell
from hrc_motion.core.collision import CollisionModel
from hrc_motion.core.kinematics import solve_grasp_ik
from hrc_motion.core.retreat import choose_retreat, retreat_candidates
from hrc_sim.core.arms import arms_state

SCENE = default_cell()
STEP = QD_MAX / 30.0
Q_GRASP = solve_grasp_ik((0.45, -0.25, 0.15), yaw=0.0).q


def model_with_hand_at(hand_xy, inflation=0.02) -> CollisionModel:
    model = CollisionModel(SCENE, inflation=inflation)
    model.set_human_arms(arms_state(np.array([hand_xy, [0.70, 0.34]]), SCENE, 0.0))
    return model


def choose(model, q, rng_seed=0):
    steps = retreat_candidates(q, STEP, np.random.default_rng(rng_seed), 16)
    valid = lambda qs: ~model.path_in_collision(qs)  # noqa: E731
    return choose_retreat(q, steps, valid, model.min_distances, 0.02)


def test_candidates_stay_within_one_tick_of_velocity_limits():
    trail = np.array([Q_GRASP - 0.5, Q_GRASP + 0.001])
    steps = retreat_candidates(Q_GRASP, STEP, np.random.default_rng(1), 16, trail)
    assert len(steps) == 14 + 1 + 2 + 16
    assert np.all(np.abs(steps) <= STEP + 1e-12)
    assert np.all(np.max(np.abs(steps) / STEP, axis=1) > 0.999)  # each uses a full step


def test_retreat_from_a_free_configuration_moves_through_free_ones_only():
    model = model_with_hand_at([0.54, -0.28])
    before = model.min_distance(Q_GRASP)
    assert 0.02 < before < 0.06 and not model.in_collision(Q_GRASP)
    target, score = choose(model, Q_GRASP)
    assert target is not None
    assert model.min_distance(target) >= score > before
    assert model.edge_valid(Q_GRASP, target, resolution=0.005)
    assert np.all(np.abs(target - Q_GRASP) <= STEP + 1e-12)


def test_retreat_from_inside_the_inflated_zone_moves_out_never_closer():
    # An arm reached into the inflated robot (the start is rejected): the target is free and
    # every configuration on the way is farther from the arm than the start.
    model = model_with_hand_at([0.52, -0.27])
    before = model.min_distance(Q_GRASP)
    assert before > 0.0 and model.in_collision(Q_GRASP)
    target, score = choose(model, Q_GRASP)
    assert target is not None and not model.in_collision(target)
    fractions = np.linspace(0.0, 1.0, 60)[1:, None]
    assert np.all(model.min_distances(Q_GRASP + fractions * (target - Q_GRASP)) > before)


def test_no_retreat_without_a_human_or_when_nothing_improves():
    model = CollisionModel(SCENE)
    target, score = choose(model, Q_GRASP)  # clearance inf everywhere: nothing beats it
    assert target is None and score == -np.inf


def test_retreat_never_leaves_the_joint_limits():
    model = model_with_hand_at([0.52, -0.27])
    q = np.clip(Q_GRASP, Q_MIN + 1e-4, Q_MAX - 1e-4)
    q[3] = Q_MAX[3] - 1e-4  # elbow at its limit
    target, _ = choose(model, q)
    if target is not None:
        assert np.all(target >= Q_MIN) and np.all(target <= Q_MAX)


def test_retreat_rejects_every_candidate_the_checker_rejects():
    model = model_with_hand_at([0.52, -0.27])
    target, _ = choose_retreat(Q_GRASP, retreat_candidates(Q_GRASP, STEP,
                                                            np.random.default_rng(0), 16),
                               lambda qs: np.zeros(len(qs), bool), model.min_distances, 0.02)
    assert target is None


def test_deep_in_the_inflated_zone_only_the_escape_rule_finds_a_way_out():
    # 9 mm from the hand (inflation 20 mm): no one-tick step has every sample accepted, but
    # with the way checked against table and bin only, a target the checker accepts exists,
    # reached through configurations each farther from the hand than the start.
    model = model_with_hand_at([0.505, -0.26])
    before = model.min_distance(Q_GRASP)
    assert 0.0 < before < 0.01
    assert choose(model, Q_GRASP)[0] is None
    static = CollisionModel(SCENE)
    steps = retreat_candidates(Q_GRASP, STEP, np.random.default_rng(0), 16)
    target, _ = choose_retreat(Q_GRASP, steps, lambda qs: ~model.path_in_collision(qs),
                               model.min_distances, 0.02,
                               way_valid=lambda qs: ~static.path_in_collision(qs))
    assert target is not None and not model.in_collision(target)
    fractions = np.linspace(0.0, 1.0, 60)[1:, None]
    way = Q_GRASP + fractions * (target - Q_GRASP)
    assert np.all(model.min_distances(way) > before)
    assert not static.path_in_collision(way).any()


def test_lift_directions_become_candidates_within_one_tick():
    from hrc_motion.core.kinematics import cartesian_directions, grasp_pose

    lift = cartesian_directions(Q_GRASP, np.array([[0.0, 0.0, 1.0]]))
    without = retreat_candidates(Q_GRASP, STEP, np.random.default_rng(0), 0)
    steps = retreat_candidates(Q_GRASP, STEP, np.random.default_rng(0), 0, lift=lift)
    assert len(steps) == len(without) + 1
    up = steps[-1]
    assert np.all(np.abs(up) <= STEP + 1e-12) and np.isclose(np.max(np.abs(up) / STEP), 1.0)
    assert grasp_pose(Q_GRASP + up)[2, 3] > grasp_pose(Q_GRASP)[2, 3] + 0.005


def test_a_preferred_step_wins_only_when_it_is_good_enough():
    model = model_with_hand_at([0.54, -0.28])
    steps = retreat_candidates(Q_GRASP, STEP, np.random.default_rng(0), 16)
    valid = lambda qs: ~model.path_in_collision(qs)  # noqa: E731
    best, best_score = choose_retreat(Q_GRASP, steps, valid, model.min_distances, 0.02)
    alone = np.array([choose_retreat(Q_GRASP, step[None], valid, model.min_distances,
                                     0.02)[1] for step in steps])
    runner_up = int(np.argsort(alone)[-2])  # a step that gains on holding, not the best
    assert np.isfinite(alone[runner_up])
    assert not np.allclose(Q_GRASP + steps[runner_up], best)
    preferred = np.zeros(len(steps), dtype=bool)
    preferred[runner_up] = True
    target, score = choose_retreat(Q_GRASP, steps, valid, model.min_distances, 0.02,
                                   preferred=preferred, good_enough=0.0)
    np.testing.assert_allclose(target, Q_GRASP + steps[runner_up])
    assert 0.0 <= score <= best_score
    target, score = choose_retreat(Q_GRASP, steps, valid, model.min_distances, 0.02,
                                   preferred=preferred, good_enough=best_score + 1e-3)
    np.testing.assert_allclose(target, best)  # not good enough: the best of all
    assert score == best_score
