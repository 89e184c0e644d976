"""swept_arms: the observed arms plus each primitive moved on by one tick of its velocity;
arms_after: the arms where they will be (not swept)."""

from __future__ import annotations

import numpy as np
import pytest
from hrc_domain.scene import default_cell
from hrc_domain.types import HumanArmsState
from hrc_motion.core.arm_prediction import arms_after, swept_arms
from hrc_motion.core.arms_view import ArmsView
from hrc_motion.core.obstacles import HumanObstacles
from hrc_sim.core.arms import arms_state

SCENE = default_cell()
PERIOD = 1.0 / 30.0


def arms(t: float, hands) -> HumanArmsState:
    return arms_state(np.array(hands, dtype=float), SCENE, t)


def test_a_moving_hand_is_extrapolated_one_tick_ahead():
    before = arms(0.0, [[0.40, -0.20], [0.70, 0.30]])
    now = arms(PERIOD, [[0.41, -0.20], [0.70, 0.30]])  # left hand: 0.3 m/s along +x
    swept = swept_arms(before, now, PERIOD, max_speed=1.0)
    assert swept.stamp == now.stamp
    assert swept.capsules[: len(now.capsules)] == now.capsules
    added = swept.capsules[len(now.capsules):]
    assert added and all(c.side == now.capsules[0].side for c in added)  # the right arm is still
    sphere = next(c for c in added if c.kind == now.capsules[1].kind)
    np.testing.assert_allclose(sphere.start - now.capsules[1].start, [0.01, 0.0, 0.0], atol=1e-9)


def test_still_arms_add_nothing():
    before = arms(0.0, [[0.40, -0.20], [0.70, 0.30]])
    now = arms(PERIOD, [[0.40, -0.20], [0.70, 0.30]])
    assert swept_arms(before, now, PERIOD, 1.0).capsules == now.capsules


@pytest.mark.parametrize("previous", [None, "same stamp", "later stamp", "other layout"])
def test_no_prediction_without_an_earlier_comparable_observation(previous):
    now = arms(1.0, [[0.40, -0.20], [0.70, 0.30]])
    earlier = {None: None,
               "same stamp": arms(1.0, [[0.30, -0.20], [0.70, 0.30]]),
               "later stamp": arms(2.0, [[0.30, -0.20], [0.70, 0.30]]),
               "other layout": HumanArmsState(0.5, now.capsules[:2])}[previous]
    assert swept_arms(earlier, now, PERIOD, 1.0) is now


def test_a_jump_in_the_data_is_capped_at_the_speed_bound():
    before = arms(0.0, [[0.30, -0.20], [0.70, 0.30]])
    now = arms(PERIOD, [[0.60, -0.20], [0.70, 0.30]])  # 0.3 m in one tick: a jump
    added = swept_arms(before, now, PERIOD, max_speed=0.6).capsules[len(now.capsules):]
    for capsule in added:
        source = next(c for c in now.capsules if (c.side, c.kind) == (capsule.side, capsule.kind))
        assert np.linalg.norm(capsule.start - source.start) <= 0.6 * PERIOD + 1e-9


def test_copies_cover_a_long_horizon_without_gaps():
    before = arms(0.0, [[0.40, -0.20], [0.70, 0.30]])
    now = arms(PERIOD, [[0.41, -0.20], [0.70, 0.30]])
    swept = swept_arms(before, now, 9 * PERIOD, max_speed=1.0, copies=9)
    spheres = [c for c in swept.capsules[len(now.capsules):] if c.kind == now.capsules[1].kind]
    offsets = [c.start[0] - now.capsules[1].start[0] for c in spheres]
    np.testing.assert_allclose(offsets, 0.01 * np.arange(1, 10), atol=1e-9)


def test_arms_after_moves_every_primitive_and_keeps_none_of_the_old():
    before = arms(0.0, [[0.40, -0.20], [0.70, 0.30]])
    now = arms(PERIOD, [[0.41, -0.20], [0.70, 0.30]])  # left hand: 0.3 m/s along +x
    later = arms_after(before, now, 3 * PERIOD, max_speed=1.0)
    assert later.stamp == now.stamp and len(later.capsules) == len(now.capsules)
    for moved, source in zip(later.capsules, now.capsules):
        assert (moved.side, moved.kind, moved.radius) == (source.side, source.kind, source.radius)
        expected = [0.03, 0.0, 0.0] if source.side == now.capsules[0].side else [0.0, 0.0, 0.0]
        np.testing.assert_allclose(moved.start - source.start, expected, atol=1e-9)
    assert arms_after(None, now, PERIOD, 1.0) is now


def test_arms_after_caps_a_jump_like_the_sweep():
    before = arms(0.0, [[0.30, -0.20], [0.70, 0.30]])
    now = arms(PERIOD, [[0.60, -0.20], [0.70, 0.30]])
    later = arms_after(before, now, PERIOD, max_speed=0.6)
    for moved, source in zip(later.capsules, now.capsules):
        assert np.linalg.norm(moved.start - source.start) <= 0.6 * PERIOD + 1e-9


def test_a_moved_capsule_equals_one_built_and_validated_there():
    now = arms(PERIOD, [[0.41, -0.20], [0.70, 0.30]])
    shift = np.array([0.01, -0.02, 0.0])
    for source in now.capsules:
        moved = source.moved(shift, 2 * shift)
        built = type(source)(source.side, source.kind, source.start + shift,
                             source.end + 2 * shift, source.radius)
        assert np.array_equal(moved.start, built.start)
        assert np.array_equal(moved.end, built.end)
        assert (moved.side, moved.kind, moved.radius) == (built.side, built.kind, built.radius)
        assert not moved.start.flags.writeable and not moved.end.flags.writeable
        with pytest.raises(ValueError, match="finite"):
            source.moved(np.array([np.nan, 0.0, 0.0]), shift)


@pytest.mark.parametrize("predict", [True, False])
def test_arms_view_holds_the_sweeps_of_the_latest_observations(predict):
    """ArmsView's arrays are the primitives of swept_arms / arms_after, bit for bit, over a
    sequence of observations (a first one, moving ones, a repeated stamp, a restarted clock,
    still arms)."""
    view = ArmsView(PERIOD, 0.3, predict_arms=predict, horizon_ticks=9)
    rng = np.random.default_rng(0)
    hands = np.array([[0.5, -0.2], [0.5, 0.2]])
    observed = []
    for tick in range(14):
        if tick not in (10, 11):  # still at ticks 10 and 11
            hands = hands + rng.normal(size=(2, 2)) * 0.01
        t = (tick - 8 if tick >= 8 else tick) * PERIOD  # the clock restarts at tick 8
        state = arms(t, hands)
        if tick == 5:
            state = arms(observed[-1].stamp, hands)  # a repeated stamp
        view.observe(state)
        older, newer = view._observed
        observed.append(state)
        expected = {
            "checked": swept_arms(older, state, PERIOD, 0.3) if predict else state,
            "ahead": swept_arms(older, state, 9 * PERIOD, 0.3, copies=9),
        }
        for name, want in expected.items():
            got, want = getattr(view, name), HumanObstacles.from_capsules(want)
            for field in ("start", "end", "radius"):
                assert np.array_equal(getattr(got, field), getattr(want, field))
        for k in (1, 4):
            got = view.after(k)
            want = HumanObstacles.from_capsules(arms_after(older, newer, k * PERIOD, 0.3))
            assert np.array_equal(got.start, want.start) and np.array_equal(got.end, want.end)
    view.clear()
    assert len(view.checked) == 0


def test_obstacles_from_capsules_hold_their_values():
    state = arms(0.0, [[0.5, -0.2], [0.5, 0.2]])
    obstacles = HumanObstacles.from_capsules(state)
    assert len(obstacles) == len(state.capsules) == 4
    for row, capsule in enumerate(state.capsules):
        assert np.array_equal(obstacles.start[row], capsule.start)
        assert np.array_equal(obstacles.end[row], capsule.end)
        assert obstacles.radius[row] == capsule.radius
    assert obstacles.capsules == state.capsules
    assert len(HumanObstacles.from_capsules(())) == 0
    with pytest.raises(TypeError):
        HumanObstacles.from_capsules([object()])
    with pytest.raises(ValueError):
        HumanObstacles(np.zeros((2, 3)), np.zeros((1, 3)), np.ones(2))
