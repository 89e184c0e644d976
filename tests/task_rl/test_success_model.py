"""The learned task planner: per-block features, the success model, its strategy and the
collect → fit → evaluate path on the real in-process twin."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hrc_domain.scene import default_cell
from hrc_domain.types import Block, Capsule, CapsuleKind, HumanArmsState, Side
from hrc_task_rl.core.block_features import FAR, FEATURE_NAMES, BlockFeatures
from hrc_task_rl.core.goal_check import GripperColumnCheck
from hrc_task_rl.core.grid import ActionMap
from hrc_task_rl.core.strategies import PlannerView, make_strategy
from hrc_task_rl.core.success_model import SuccessModel
from hrc_task_rl.core.task import nearest_block

from hrc_task_rl import learn_success, paired

SCENE = default_cell()
NEAR, FAR_BLOCK = Block(0, (0.50, 0.10, 0.025)), Block(1, (0.40, -0.25, 0.025))


def hand_at(xy, stamp) -> HumanArmsState:
    x, y = xy
    return HumanArmsState(stamp, (
        Capsule(Side.LEFT, CapsuleKind.CYLINDER, (x, y, 0.1), (x + 0.28, y, 0.1), 0.045),
        Capsule(Side.LEFT, CapsuleKind.SPHERE, (x, y, 0.1), (x, y, 0.1), 0.06)))


def column(name):
    return FEATURE_NAMES.index(name)


def test_features_measure_the_hands_now_and_remembered():
    features = BlockFeatures(SCENE, max_steps=20, memory_tau=10.0)
    features.observe(hand_at((0.50, 0.10), stamp=0.0))
    now = hand_at((0.80, -0.45), stamp=5.0)  # the forearm points away (+x) from the blocks
    features.observe(now)
    rows = features.rows((NEAR, FAR_BLOCK), now, steps_taken=5)
    assert rows.shape == (2, len(FEATURE_NAMES))
    assert rows[0, column("hand_now")] == pytest.approx(math.hypot(0.30, 0.55))
    assert rows[0, column("forearm_now")] == pytest.approx(math.hypot(0.30, 0.55))
    # The hand was on block 0 five seconds ago: memory = 0 + FAR (1 - e^-0.5), nearer than
    # the hand now.
    assert rows[0, column("hand_memory")] == pytest.approx(FAR * (1 - math.exp(-0.5)))
    decay = math.exp(-0.5)
    mean = (decay * np.array([0.50, 0.10]) + np.array([0.80, -0.45])) / (1 + decay)
    assert rows[1, column("hand_mean")] == pytest.approx(np.linalg.norm(mean - [0.40, -0.25]))
    assert rows[1, column("reach")] == pytest.approx(math.hypot(0.40, 0.25))
    assert rows[1, column("to_bin")] == pytest.approx(math.hypot(0.40, 0.30))
    assert rows[0, column("steps_left")] == pytest.approx(0.75)
    features.reset()
    empty = HumanArmsState(6.0, ())
    features.observe(empty)
    rows = features.rows((NEAR,), empty, 0)
    assert rows[0, :4] == pytest.approx([FAR] * 4)


def test_features_reject_bad_settings():
    with pytest.raises(ValueError, match="memory_tau"):
        BlockFeatures(SCENE, 20, memory_tau=0.0)
    with pytest.raises(ValueError, match="max_steps"):
        BlockFeatures(SCENE, 0)


def synthetic_rows(n=400, seed=0):
    """Rows where success depends on the hand being far (the scene's real dependence)."""
    rng = np.random.default_rng(seed)
    rows = rng.uniform(0.0, 1.0, (n, len(FEATURE_NAMES)))
    achieved = rows[:, column("hand_now")] + 0.05 * rng.standard_normal(n) > 0.15
    return rows, achieved


def test_model_learns_the_dependence_and_round_trips(tmp_path):
    rows, achieved = synthetic_rows()
    model = SuccessModel.fit(rows, achieved, info={"seeds": "synthetic"})
    near, far = rows.copy()[:1], rows.copy()[:1]
    near[0, column("hand_now")], far[0, column("hand_now")] = 0.02, 0.6
    assert model.probability(near)[0] < 0.2 < 0.8 < model.probability(far)[0]
    path = tmp_path / "model.json"
    model.save(path)
    loaded = SuccessModel.load(path)
    assert np.array_equal(loaded.probability(rows), model.probability(rows))
    assert loaded.info["samples"] == len(rows) and loaded.info["seeds"] == "synthetic"
    data = json.loads(path.read_text())
    data["features"] = data["features"][:-1]
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="features"):
        SuccessModel.load(path)


def test_model_rejects_bad_training_data():
    rows, _ = synthetic_rows(10)
    with pytest.raises(ValueError, match="labels"):
        SuccessModel.fit(rows, np.full(10, 2.0))
    with pytest.raises(ValueError, match="rows"):
        SuccessModel.fit(rows[:, :3], np.ones(10))


def test_learned_strategy_takes_the_free_block_it_rates_best():
    model = SuccessModel.fit(*synthetic_rows())
    actions = ActionMap(SCENE)
    strategy = make_strategy("learned", actions, GripperColumnCheck(SCENE), model=model)
    strategy.reset(0)
    arms = hand_at((0.62, 0.18), stamp=0.0)  # near block 0, its goal still free
    view = PlannerView(np.zeros((3, 10, 10), np.float32), (NEAR, FAR_BLOCK), arms)
    assert not GripperColumnCheck(SCENE)(NEAR, arms)
    chosen = nearest_block(actions.to_xy(strategy.act(view)), (NEAR, FAR_BLOCK))[0]
    assert chosen.id == FAR_BLOCK.id
    with pytest.raises(ValueError, match="model"):
        make_strategy("learned", actions, GripperColumnCheck(SCENE))


def test_collect_fit_and_evaluate_on_the_twin(tmp_path):
    env = {"physics": "kinematic", "num_to_pick": 2, "max_steps": 3}
    rows = tmp_path / "rows.npz"
    assert learn_success.main(["collect", "--seeds", "10000", "--env-kwargs",
                               json.dumps(env), "--out", str(rows), "--no-progress"]) == 0
    with np.load(rows) as data:
        assert len(data["achieved"]) >= 2 and data["rows"].shape[1] == len(FEATURE_NAMES)
        assert set(data["seed"].tolist()) == {10000}
    model = tmp_path / "learned.json"
    assert learn_success.main(["fit", str(rows), "--out", str(model)]) == 0
    out = tmp_path / "paired.csv"
    assert paired.main(["--strategies", f"learned:{model}", "--reference", f"learned:{model}",
                        "--seeds", "4000",
                        "--workers", "1", "--no-progress", "--env-kwargs", json.dumps(env),
                        "--csv", str(out)]) == 0
    assert "learned" in out.read_text()


def test_collect_refuses_held_out_seeds(tmp_path):
    with pytest.raises(SystemExit) as exit_info:
        learn_success.main(["collect", "--seeds", "5000", "--out", str(tmp_path / "x.npz")])
    assert exit_info.value.code == 2


def test_with_a_confidence_bar_the_contested_safe_block_goes_first():
    model = SuccessModel.fit(*synthetic_rows())
    actions = ActionMap(SCENE)
    arms = hand_at((0.62, 0.30), stamp=0.0)
    nearer, farther = Block(0, (0.55, 0.12, 0.025)), Block(1, (0.35, -0.30, 0.025))
    blocks = (nearer, farther)
    view = PlannerView(np.zeros((3, 10, 10), np.float32), blocks, arms)
    check = GripperColumnCheck(SCENE)
    assert not check(nearer, arms) and not check(farther, arms)

    def choice(bar):
        strategy = make_strategy("learned", actions, check,
                                 model=model.with_min_probability(bar))
        strategy.reset(0)
        return nearest_block(actions.to_xy(strategy.act(view)), blocks)[0].id

    assert choice(None) == farther.id  # the most likely to succeed
    assert choice(0.6) == nearer.id  # both clear the bar: the one nearer the human first
    assert choice(0.999) == farther.id  # none clears it: the most likely
    with pytest.raises(ValueError, match="min_probability"):
        model.with_min_probability(1.5)
