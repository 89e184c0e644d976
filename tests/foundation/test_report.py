"""The evaluation report round-trips its CSV and renders every table row and figure."""

from __future__ import annotations

from hrc_metrics import episode_metrics
from hrc_report import read_csv, write_report


def test_report_files(tmp_path):
    records = []
    for model in ("gaussian", "uniform"):
        for strategy, replans in (("ppo", 0), ("random", 3), ("sequential", 2)):
            for episode in range(5):
                for step in range(6):
                    records.append({"strategy": strategy, "human_model": model,
                                    "episode": episode, "seed": 100 + episode,
                                    "achieved": (step + episode) % 4 != 0,
                                    "replans": replans + step % 2, "contacts": 0,
                                    "min_distance": 0.05 + 0.01 * step})
    episodes = episode_metrics(records)
    paths = write_report(episodes, tmp_path)
    assert read_csv(paths["csv"]) == episodes
    text = paths["report"].read_text()
    for model in ("gaussian", "uniform"):
        for strategy in ("ppo", "random", "sequential"):
            assert f"| {model} | {strategy} | 5 |" in text
        assert paths[f"bars_{model}"].stat().st_size > 1000
        assert f"| {model} | replans | random |" in text
