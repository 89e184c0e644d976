"""The paired protocol: its statistics on known numbers, the seed sets, and the CLI end to end."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hrc_task_rl.core.seeds import SEED_SETS, TRAIN_SEED_START, parse_seeds
from hrc_task_rl.paired import blocks_per_minute, main, paired_difference
from task_rl_scripted import make_scripted_env


def test_paired_difference_t_interval_and_wilcoxon():
    reference = np.array([4.0, 4.0, 4.0, 4.0])
    d = paired_difference(np.array([3.0, 5.0, 2.0, 7.0]), reference)
    # differences -1, 1, -2, 3: mean 0.25, sd sqrt(4.9167), t(0.975, 3) = 3.18245
    half = 3.182446305 * math.sqrt(((1.25**2 + 0.75**2 + 2.25**2 + 2.75**2) / 3) / 4)
    assert d["n"] == 4 and d["mean_difference"] == pytest.approx(0.25)
    assert (d["ci_low"], d["ci_high"]) == pytest.approx((0.25 - half, 0.25 + half))
    assert d["relative"] == pytest.approx(0.25 / 4.0)
    # ten differences, all negative: the exact two-sided signed-rank p is 2 / 2**10
    ten = paired_difference(np.arange(10.0), np.arange(10.0) + np.arange(1, 11))
    assert ten["wilcoxon_p"] == pytest.approx(2 / 2**10)
    assert paired_difference(reference, reference)["wilcoxon_p"] == 1.0


def test_seed_sets_are_disjoint_and_below_the_training_seeds():
    validation, test = set(SEED_SETS["validation"]), set(SEED_SETS["test"])
    assert not validation & test and len(test) >= 100
    assert max(validation | test) < TRAIN_SEED_START
    assert parse_seeds("test:30") == list(range(5000, 5030))
    assert parse_seeds("4000-4002") == [4000, 4001, 4002] and parse_seeds("3,9") == [3, 9]
    with pytest.raises(ValueError, match="set name"):
        parse_seeds("train")
    env = make_scripted_env()
    env.reset(seed=5000)
    drawn = []
    for _ in range(50):
        env.reset()
        drawn.append(env.episode_seed)
    assert min(drawn) >= TRAIN_SEED_START
    from hrc_task_rl.core.training import TrainConfig

    with pytest.raises(ValueError, match="test seeds"):
        TrainConfig(out_dir=Path("unused"), seed=5098, n_envs=2, n_steps=200)
    TrainConfig(out_dir=Path("unused"), seed=0, n_envs=2, n_steps=200)


def test_protocol_motion_is_the_graph_evaluations():
    from hrc_graph_run import DETERMINISTIC_MOTION
    from hrc_task_rl.paired import PROTOCOL_MOTION

    assert PROTOCOL_MOTION == DETERMINISTIC_MOTION


def test_blocks_per_minute():
    assert blocks_per_minute({"picked": 3, "sim_time": 90.0}) == pytest.approx(2.0)
    assert math.isnan(blocks_per_minute({"picked": 0, "sim_time": 0.0}))


def test_cli_runs_strategies_on_the_same_seeds_and_rereads_its_csv(tmp_path, capsys):
    import csv

    out = tmp_path / "paired.csv"
    assert main(["--strategies", "logical,oracle", "--seeds", "5000-5001",
                 "--env-kwargs", '{"num_to_pick": 1, "max_steps": 2}', "--workers", "1",
                 "--csv", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "2 seeds common" in printed and "paired vs logical" in printed
    with out.open() as handle:
        rows = list(csv.DictReader(handle))
    assert sorted((r["strategy"], r["seed"]) for r in rows) == [
        ("logical", "5000"), ("logical", "5001"), ("oracle", "5000"), ("oracle", "5001")]
    assert all(float(r["sim_time"]) > 0 and r["human"] == "gaussian" for r in rows)
    assert main(["--from-csv", str(out)]) == 0
    assert capsys.readouterr().out.strip() == printed.strip()
    with pytest.raises(SystemExit):
        main(["--strategies", "logical,greedy", "--seeds", "test"])
