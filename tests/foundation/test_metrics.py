"""Episode metrics and statistics from step records."""

from __future__ import annotations

import pytest
from hrc_metrics import compare, episode_metrics, summarize


def record(strategy, episode, achieved, replans, model="gaussian", seed=None, contacts=0,
           min_distance=0.1):
    return {"strategy": strategy, "human_model": model, "episode": episode,
            "seed": seed if seed is not None else episode, "achieved": achieved,
            "replans": replans, "contacts": contacts, "min_distance": min_distance}


def test_episode_metrics_count_failures_and_replans():
    records = [record("ppo", 0, True, 1), record("ppo", 0, False, 2, min_distance=0.03),
               record("ppo", 0, True, 0), record("ppo", 1, True, 0),
               record("random", 0, False, 4, contacts=1)]
    episodes = episode_metrics(records)
    assert [(e.strategy, e.episode, e.steps, e.achieved, e.failures, e.replans) for e in episodes
            ] == [("ppo", 0, 3, 2, 1, 3), ("ppo", 1, 1, 1, 0, 0), ("random", 0, 1, 0, 1, 4)]
    assert episodes[0].min_distance == 0.03
    assert episodes[2].contacts == 1


def test_summary_mean_std_ci():
    episodes = episode_metrics([record("ppo", i, i % 2 == 0, i) for i in range(4)])
    (summary,) = summarize(episodes, "replans")
    assert summary.n == 4 and summary.mean == 1.5
    assert summary.std == pytest.approx(1.2909944)
    # t(0.975, 3) = 3.182446; half width = t * std / sqrt(4)
    assert summary.ci95_high - summary.mean == pytest.approx(3.182446 * 1.2909944 / 2, rel=1e-5)


def test_mann_whitney_detects_a_clear_difference_and_not_a_tie():
    records = [record("ppo", i, True, 0) for i in range(20)]
    records += [record("random", i, True, 5 + i % 3) for i in range(20)]
    records += [record("logical", i, True, 0) for i in range(20)]
    results = {c.baseline: c for c in compare(episode_metrics(records), "replans", "ppo")}
    assert results["random"].p_value < 1e-6
    assert results["logical"].p_value == 1.0
