"""Evaluation outputs: CSV of episode metrics, markdown report and figures (paper Figs. 8, 9).

`write_report(episodes, out_dir)` writes
  episodes.csv            one row per episode (hrc_metrics.EPISODE_FIELDS)
  report.md               mean ± std and 95 % CI per strategy and human model, and Mann-Whitney U
                          tests of `reference` (default ppo) against every baseline
  bars_<model>.png        mean with standard-deviation error bars of task failures and
                          replanning requests per strategy, one figure per human model
"""

from __future__ import annotations

import csv
from pathlib import Path

from hrc_metrics import EPISODE_FIELDS, EpisodeMetrics, compare, summarize

METRICS = (("failures", "task failure count"), ("replans", "replanning requests"))


def write_csv(episodes: list[EpisodeMetrics], path: Path) -> None:
    with open(path, "w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=EPISODE_FIELDS)
        writer.writeheader()
        for episode in episodes:
            writer.writerow(episode.as_row())


def read_csv(path: Path) -> list[EpisodeMetrics]:
    types = {name: field.type for name, field in EpisodeMetrics.__dataclass_fields__.items()}
    casts = {"int": int, "float": float, "str": str}
    with open(path, newline="") as stream:
        return [EpisodeMetrics(**{k: casts[str(types[k])](v) for k, v in row.items()})
                for row in csv.DictReader(stream)]


def bar_figure(episodes: list[EpisodeMetrics], human_model: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(METRICS), figsize=(4.2 * len(METRICS), 3.4))
    for axis, (metric, label) in zip(axes, METRICS):
        rows = [s for s in summarize(episodes, metric) if s.human_model == human_model]
        axis.bar([s.strategy for s in rows], [s.mean for s in rows], color="tab:blue")
        axis.errorbar([s.strategy for s in rows], [s.mean for s in rows],
                      yerr=[s.std for s in rows], fmt="none", ecolor="tab:orange", capsize=5)
        axis.set_title(f"{label} ({human_model} arms)")
        axis.set_ylabel(f"{label} per episode")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def markdown(episodes: list[EpisodeMetrics], reference: str = "ppo") -> str:
    lines = ["| human model | strategy | n | failures mean ± std [95 % CI] | "
             "replans mean ± std [95 % CI] | contacts | min distance (m) |",
             "|---|---|---|---|---|---|---|"]
    failures = {(s.human_model, s.strategy): s for s in summarize(episodes, "failures")}
    replans = {(s.human_model, s.strategy): s for s in summarize(episodes, "replans")}
    for key in sorted(failures):
        f, r = failures[key], replans[key]
        group = [e for e in episodes if (e.human_model, e.strategy) == key]
        lines.append(
            f"| {key[0]} | {key[1]} | {f.n} | {f.mean:.2f} ± {f.std:.2f} "
            f"[{f.ci95_low:.2f}, {f.ci95_high:.2f}] | {r.mean:.2f} ± {r.std:.2f} "
            f"[{r.ci95_low:.2f}, {r.ci95_high:.2f}] | {sum(e.contacts for e in group)} | "
            f"{min(e.min_distance for e in group):.3f} |")
    tests = [c for metric, _ in METRICS for c in compare(episodes, metric, reference)]
    if tests:
        lines += ["", f"Mann-Whitney U (two-sided), {reference} vs each baseline:", "",
                  "| human model | metric | baseline | U | p |", "|---|---|---|---|---|"]
        lines += [f"| {c.human_model} | {c.metric} | {c.baseline} | {c.u_statistic:.1f} | "
                  f"{c.p_value:.3g} |" for c in tests]
    return "\n".join(lines) + "\n"


def write_report(episodes: list[EpisodeMetrics], out_dir: Path, reference: str = "ppo",
                 title: str = "hrc evaluation") -> dict[str, Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"csv": out_dir / "episodes.csv", "report": out_dir / "report.md"}
    write_csv(episodes, paths["csv"])
    figures = []
    for model in sorted({e.human_model for e in episodes}):
        path = out_dir / f"bars_{model}.png"
        bar_figure(episodes, model, path)
        paths[f"bars_{model}"] = path
        figures.append(f"![{model}]({path.name})")
    paths["report"].write_text(f"# {title}\n\n{markdown(episodes, reference)}\n"
                               + "\n".join(figures) + "\n")
    return paths
