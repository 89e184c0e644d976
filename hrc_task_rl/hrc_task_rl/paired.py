"""`paired`: the claims protocol — every strategy on the same seeds, paired against a reference.

Each strategy runs the same in-process episodes (same seed: same blocks, same human motion,
whatever the robot does) per human model. Printed per human model and strategy: means of task
failures, replanning requests, contacts, picks and **blocks per minute** of scene time (blocks
in the bin over the episode's sim time: a planner that waits longer to fail less shows it);
and against the reference strategy, per metric, the mean paired difference (strategy −
reference, per seed) with its 95 % confidence interval (Student t on the paired differences),
the relative change of the mean, and the two-sided Wilcoxon signed-rank p (scipy; zero
differences dropped, p = 1 when all are zero). ``--csv`` writes one row per episode; ``--from-csv``
recomputes the tables from such files (runs done in parts).

    python -m hrc_task_rl.paired --strategies logical,oracle,random --seeds test:30 \\
        --human gaussian --workers 2 --csv runs/paired.csv
    python -m hrc_task_rl.paired --strategies logical,ppo:runs/ppo/model.zip --seeds validation

Seeds: a named set of :mod:`hrc_task_rl.core.seeds` (``validation``, ``test``, ``test:N``) or
``A-B``. ``ppo:PATH`` acts on the observation layers the model was trained with
(``hrc_task_rl.policies.model_observation``); ``ppo`` alone is the shipped zip.
``--env-kwargs`` are passed to every env (e.g. ``'{"physics": "kinematic"}'`` once the twin
has it); the motion stack runs :data:`PROTOCOL_MOTION` (bit-repeatable) unless ``"motion"``
there overrides its keys.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from .compare import (
    add_parallel_arguments,
    check_parallel_arguments,
    evaluate_strategy,
    seed_chunks,
)
from .core.parallel import map_chunks, uses_ray
from .core.seeds import parse_seeds
from .core.strategies import ALL_NAMES
from .policies import default_policy_path, model_observation

METRICS = ("failures", "replans", "blocks_per_minute")
# The motion stack plans with an iteration budget and charges a fixed latency, so an episode
# does not depend on the machine's load and a seed gives the same run every time (the graph
# evaluation's settings, launch_scripts/hrc_graph_run.DETERMINISTIC_MOTION).
PROTOCOL_MOTION = {"planning_iterations": 3000, "latency_charge": "fixed"}
HUMAN_MODELS = ("gaussian", "uniform")


def parse_strategy(label: str) -> tuple[str, str | None]:
    """``"logical"`` → (logical, None); ``"ppo:PATH"`` → (ppo, PATH); ``"learned:PATH"``."""
    name, _, model = label.partition(":")
    if name not in ALL_NAMES:
        raise ValueError(f"unknown strategy {name!r}; choose from {ALL_NAMES} "
                         "(ppo as ppo:PATH, learned as learned:PATH)")
    if name in ("ppo", "learned"):
        if not model and name == "ppo":
            model = str(default_policy_path())
        if not model or not Path(model).is_file():
            raise ValueError(f"no {name} model at {model or '(no path)'}")
    elif model:
        raise ValueError(f"only ppo and learned take a model path, got {label!r}")
    return name, model or None


def _run(label: str, human: str, seeds: list[int], env_kwargs: dict) -> list[dict]:
    """Episodes of one strategy label on one human model (a pool job)."""
    name, model = parse_strategy(label)
    kwargs = {**env_kwargs, "human_model": human}
    kwargs["motion"] = {**PROTOCOL_MOTION, **env_kwargs.get("motion", {})}
    if name == "ppo":
        layers = model_observation(model)
        if layers:
            kwargs["observation"] = layers
    rows = []
    for episode in evaluate_strategy(name, seeds, kwargs, model):
        row = episode.as_row()
        row.update(strategy=label, human=human, blocks_per_minute=blocks_per_minute(row))
        rows.append(row)
    return rows


def blocks_per_minute(row: dict) -> float:
    """Blocks in the bin per minute of the episode's scene time (nan without a sim time)."""
    sim_time = float(row["sim_time"])
    return 60.0 * float(row["picked"]) / sim_time if sim_time > 0 else math.nan


def paired_difference(values: np.ndarray, reference: np.ndarray) -> dict:
    """Mean of ``values - reference`` with its 95 % t interval, and the Wilcoxon p."""
    from scipy import stats

    difference = np.asarray(values, float) - np.asarray(reference, float)
    n = len(difference)
    mean = float(difference.mean())
    if n > 1 and difference.std(ddof=1) > 0:
        half = float(stats.t.ppf(0.975, n - 1) * difference.std(ddof=1) / math.sqrt(n))
    else:
        half = 0.0
    if np.any(difference != 0):
        p = float(stats.wilcoxon(difference, zero_method="wilcox",
                                 alternative="two-sided").pvalue)
    else:
        p = 1.0
    ref_mean = float(np.mean(reference))
    relative = mean / ref_mean if ref_mean else math.nan
    return {"n": n, "mean_difference": mean, "ci_low": mean - half, "ci_high": mean + half,
            "relative": relative, "wilcoxon_p": p}


def tables(rows: list[dict], reference: str) -> str:
    """Per human model: per-strategy means, then each strategy paired against ``reference``."""
    by_group: dict = defaultdict(lambda: defaultdict(dict))
    order: list[str] = []
    for row in rows:
        by_group[row["human"]][row["strategy"]][int(row["seed"])] = row
        if row["strategy"] not in order:
            order.append(row["strategy"])
    out = []
    for human, strategies in by_group.items():
        common = sorted(set.intersection(*(set(s) for s in strategies.values())))
        if not common:
            out.append(f"\nhuman {human}: no seed common to every strategy")
            continue
        out.append(f"\nhuman {human}: {len(common)} seeds common to every strategy "
                   f"({common[0]}..{common[-1]})")
        out.append(f"{'strategy':<28}{'failures':>10}{'replans':>9}{'contacts':>9}"
                   f"{'picked':>8}{'sim s':>8}{'blocks/min':>11}{'faulted':>8}")
        series = {}
        for label in (s for s in order if s in strategies):
            episodes = [strategies[label][seed] for seed in common]
            values = {m: np.array([float(e[m]) for e in episodes]) for m in
                      (*METRICS, "contacts", "picked", "sim_time", "faults")}
            series[label] = values
            out.append(f"{label:<28}{values['failures'].mean():>10.2f}"
                       f"{values['replans'].mean():>9.2f}{values['contacts'].sum():>9.0f}"
                       f"{values['picked'].mean():>8.2f}{values['sim_time'].mean():>8.1f}"
                       f"{np.nanmean(values['blocks_per_minute']):>11.2f}"
                       f"{int((values['faults'] > 0).sum()):>8}")
        if reference not in series:
            out.append(f"(reference {reference!r} not run: no paired comparison)")
            continue
        out.append(f"paired vs {reference} (strategy - {reference}; 95 % CI: Student t on the "
                   "paired differences; p: Wilcoxon signed-rank, two-sided)")
        out.append(f"{'strategy':<28}{'metric':<19}{'mean diff':>10}{'95 % CI':>19}"
                   f"{'change':>9}{'p':>10}")
        for label, values in series.items():
            if label == reference:
                continue
            for metric in METRICS:
                d = paired_difference(values[metric], series[reference][metric])
                out.append(f"{label:<28}{metric:<19}{d['mean_difference']:>10.2f}"
                           f"  [{d['ci_low']:>6.2f}, {d['ci_high']:>6.2f}]"
                           f"{100 * d['relative']:>8.1f}%{d['wilcoxon_p']:>10.2g}")
    return "\n".join(out)


def read_rows(paths: list[Path]) -> list[dict]:
    rows = []
    for path in paths:
        with path.open() as handle:
            rows.extend(csv.DictReader(handle))
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="paired", description=__doc__.split("\n")[0])
    parser.add_argument("--strategies", default="logical,oracle,random",
                        help="comma-separated: random, logical, sequential, contested[_*], "
                        "oracle, oracle_rollout, ppo:PATH, learned:PATH")
    parser.add_argument("--reference", default="logical", help="the strategy paired against")
    parser.add_argument("--seeds", default="test", help="validation | test[:N] | A-B | a,b")
    parser.add_argument("--human", default="gaussian",
                        help=f"comma-separated human models ({', '.join(HUMAN_MODELS)})")
    parser.add_argument("--env-kwargs", type=json.loads, default={},
                        help="in-process env keywords as JSON (every strategy)")
    parser.add_argument("--csv", type=Path, default=None, help="write one row per episode")
    parser.add_argument("--from-csv", type=Path, nargs="+", default=None,
                        help="no episodes: print the tables of these per-episode files")
    add_parallel_arguments(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    check_parallel_arguments(parser, args)
    if args.from_csv:
        print(tables(read_rows(args.from_csv), args.reference))
        return 0
    try:
        labels = [s for s in args.strategies.split(",") if s]
        for label in labels:
            parse_strategy(label)
        seeds = parse_seeds(args.seeds)
        humans = [h for h in args.human.split(",") if h]
        if not humans or any(h not in HUMAN_MODELS for h in humans):
            raise ValueError(f"--human must list models from {HUMAN_MODELS}, got {args.human!r}")
        if ("oracle_rollout" in (parse_strategy(label)[0] for label in labels)
                and uses_ray(args.workers, args.ray_address)):
            raise ValueError("oracle_rollout forks the twin's process: run it with --workers 1")
        if "human_model" in args.env_kwargs:
            raise ValueError("set the human model with --human, not --env-kwargs")
    except ValueError as exc:
        parser.error(str(exc))
    # Tasks: (strategy, human, chunk of the seeds), in a fixed order: output as a serial run's.
    jobs = [(label, human, piece, args.env_kwargs)
            for human in humans for label in labels for piece in seed_chunks(seeds, args.chunk)]
    results = map_chunks(_run, jobs, workers=args.workers, address=args.ray_address,
                         progress=not args.no_progress,
                         labels=[f"{j[0]} {j[1]} seeds {j[2][0]}..{j[2][-1]}" for j in jobs])
    rows = [row for result in results for row in result]
    if args.csv is not None:
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        with args.csv.open("w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    print(tables(rows, args.reference))
    return 0


if __name__ == "__main__":
    sys.exit(main())
