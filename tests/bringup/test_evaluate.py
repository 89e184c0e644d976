"""hrc_evaluate end to end: a small seeded evaluation writes the CSV, report and figures."""

from __future__ import annotations

import csv

import pytest
from hrc_evaluate import main as evaluate
from hrc_report import read_csv

SHORT = ["--param", "num_blocks=6", "--param", "num_to_pick=2", "--param", "max_steps=4"]


@pytest.fixture(scope="module")
def untrained_policy(tmp_path_factory):
    """An untrained PPO policy of the in-process env (the shipped one may not exist yet)."""
    import gymnasium as gym
    from stable_baselines3 import PPO

    import hrc_task_rl  # noqa: F401 - registers the env ids

    env = gym.make("HrcTask-v0")
    try:
        path = tmp_path_factory.mktemp("policy") / "ppo.zip"
        PPO("MlpPolicy", env, n_steps=16, batch_size=16, seed=0, device="cpu").save(path)
    finally:
        env.close()
    return path


@pytest.mark.slow
def test_inprocess_evaluation_writes_csv_report_and_figures(tmp_path, untrained_policy):
    training = tmp_path / "training.csv"
    with training.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["timesteps", "env", "episode_seed", "steps", "picked", "failures",
                         "goal_collisions", "replans", "contacts", "min_separation"])
        for k in range(5):
            writer.writerow([10 * (k + 1), 0, k, 8, 6, 5 - k, 0, k % 2, 0, 0.1])
    out = tmp_path / "eval"
    assert evaluate(["--mode", "inprocess", "--runs", "2", "--human-models", "uniform",
                     "--seed", "40", "--workers", "1", "--out", str(out),
                     "--model", str(untrained_policy),
                     "--training-csv", str(training), "--no-progress", *SHORT]) == 0
    episodes = read_csv(out / "episodes.csv")
    assert sorted((e.strategy, e.episode, e.seed) for e in episodes) == sorted(
        (s, k, 40 + k) for s in ("ppo", "random", "logical", "sequential") for k in (0, 1))
    assert all(1 <= e.steps <= 4 and e.failures == e.steps - e.achieved for e in episodes)
    report = (out / "report.md").read_text()
    assert "Mann-Whitney U" in report and "95 % CI" in report
    assert "| uniform | logical | 2 |" in report
    assert "--runs 2" in report  # the exact command is in the report
    for name in ("bars_uniform.png", "learning_curve.png"):
        assert (out / name).stat().st_size > 1000


@pytest.mark.slow
def test_inprocess_evaluation_repeats_bit_for_bit(tmp_path, untrained_policy):
    """Same seeds, same episodes: serially in this process and as Ray tasks on two workers of
    an embedded Ray (one episode per task), the episodes CSV is byte for byte the same (min
    separation to the last bit), as the graph evaluation's motion settings promise."""
    runs = []
    for workers in ("1", "2"):
        out = tmp_path / f"workers{workers}"
        assert evaluate(["--mode", "inprocess", "--runs", "1", "--strategies", "ppo", "logical",
                         "--human-models", "gaussian", "--seed", "12", "--workers", workers,
                         "--chunk", "1", "--out", str(out), "--model", str(untrained_policy),
                         "--no-progress", *SHORT]) == 0
        runs.append((out / "episodes.csv").read_bytes())
    assert len(read_csv(tmp_path / "workers1" / "episodes.csv")) == 2
    assert runs[0] == runs[1]


def test_missing_policy_is_said_not_faked(tmp_path, capsys):
    out = tmp_path / "eval"
    assert evaluate(["--mode", "inprocess", "--runs", "1", "--strategies", "ppo",
                     "--model", str(tmp_path / "absent.zip"), "--out", str(out),
                     "--no-progress"]) == 1
    assert "ppo NOT evaluated: no policy file" in capsys.readouterr().err


@pytest.mark.graph
@pytest.mark.slow
def test_graph_evaluation_metrics_come_from_the_bag(shm_guard, domain_id, tmp_path):
    out = tmp_path / "eval"
    assert evaluate(["--runs", "1", "--strategies", "random", "sequential", "--human-models",
                     "gaussian", "--seed", "5", "--out", str(out), "--domain", str(domain_id),
                     "--no-progress", *SHORT]) == 0
    episodes = read_csv(out / "episodes.csv")
    assert [(e.strategy, e.seed) for e in episodes] == [("random", 5), ("sequential", 5)]
    assert (out / "bag" / "metadata.yaml").exists()
    assert "Metrics recomputed from the bag" in (out / "report.md").read_text()
    # The report can be rebuilt from the bag alone, with the same episodes.
    again = tmp_path / "again"
    assert evaluate(["--from-bags", str(out / "bag"), "--out", str(again)]) == 0
    assert read_csv(again / "episodes.csv") == episodes
