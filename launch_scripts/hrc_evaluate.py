"""`evaluate`: the paper's evaluation — N seeded runs x strategies x human models.

Usage:
  python launch_scripts/hrc_evaluate.py [--runs 20] [--mode graph|inprocess] [--out DIR] ...

graph (default): one fresh ROS graph per (strategy, human model) — sim_node in sync mode,
  motion_server, a task_planner with ``episodes:=N`` — every run recorded into one MCAP bag
  (`OUT/bag`, hrc_bag.DEFAULT_TOPICS); the metrics are recomputed from that bag alone.
inprocess: the same episodes on the in-process twin through hrc_task_rl.compare's
  `evaluate_strategy` (no DDS; much faster), (strategy, human model, seed chunk) pieces as Ray
  tasks (``--workers``, ``--ray-address``; hrc_task_rl.core.parallel), with the graph
  mode's deterministic motion settings (hrc_graph_run.DETERMINISTIC_MOTION): bit-repeatable.

Episode k of every (strategy, human model) uses seed ``--seed + k``. Outputs in OUT:
episodes.csv, report.md (mean ± std, 95 % CI, Mann-Whitney U of ppo vs each baseline),
bars_<model>.png (paper Figs. 8, 9), learning_curve.png (Fig. 7, from a training episodes.csv)
and replanning_dilemma.png (Fig. 3, copied from bench/replanning_dilemma.py's output) when
those inputs exist.
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
import time
from pathlib import Path

from hrc_metrics import EpisodeMetrics, summarize
from hrc_report import write_report

ROOT = Path(__file__).resolve().parent.parent
STRATEGIES = ("ppo", "random", "logical", "sequential")
HUMAN_MODELS = ("gaussian", "uniform")


def deterministic_motion() -> dict:
    """The motion settings of both modes (hrc_graph_run.DETERMINISTIC_MOTION), a copy."""
    from hrc_graph_run import DETERMINISTIC_MOTION

    return dict(DETERMINISTIC_MOTION)


def default_policy() -> Path:
    from hrc_task_rl.policies import default_policy_path

    return Path(default_policy_path())


# --------------------------------------------------------------------------- in-process
def run_inprocess(strategies: list[str], human_models: list[str], seeds: list[int],
                  env_kwargs: dict, model: str | None, options) -> list[EpisodeMetrics]:
    """Every (strategy, human model) on the given seeds, in (human model, strategy, seed) order,
    as Ray tasks of ``options.chunk`` seeds (hrc_task_rl.core.parallel); episodes numbered
    from ``options.seed``."""
    from hrc_task_rl.compare import evaluate_strategy, seed_chunks
    from hrc_task_rl.core.parallel import map_chunks

    chunks = [(s, part, {**env_kwargs, "human_model": h}, model if s == "ppo" else None)
              for h in human_models for s in strategies
              for part in seed_chunks(seeds, options.chunk)]
    done = map_chunks(evaluate_strategy, chunks, workers=options.workers,
                      address=options.ray_address, progress=not options.no_progress,
                      labels=[f"{c[0]}/{c[2]['human_model']} seeds {c[1][0]}..{c[1][-1]}"
                              for c in chunks])
    return [EpisodeMetrics(
        strategy=chunk[0], human_model=chunk[2]["human_model"],
        episode=summary.seed - options.seed, seed=summary.seed, steps=summary.steps,
        achieved=summary.picked, failures=summary.failures, replans=summary.replans,
        contacts=summary.contacts, min_distance=float(summary.min_separation))
        for chunk, summaries in zip(chunks, done) for summary in summaries]


# --------------------------------------------------------------------------- graph
def run_graph(strategies: list[str], human_models: list[str], runs: int, seed0: int,
              out_dir: Path, planner_params: dict, model: str | None, domain_id: int | None,
              progress, perception: bool = False) -> tuple[list[EpisodeMetrics], Path]:
    """Every (strategy, human model) through the live graph; metrics FROM THE BAG."""
    from hrc_graph_run import GraphRun, bag_episodes

    with GraphRun(out_dir, domain_id=domain_id, perception=perception) as run:
        for human_model in human_models:
            for strategy in strategies:
                seen: set[int] = set()

                def on_record(message, seen=seen):
                    if message.episode not in seen:  # a new episode: the previous one ended
                        if seen:
                            progress.update(1)
                        seen.add(message.episode)

                params = dict(planner_params)
                if strategy == "ppo" and model:
                    params["model_path"] = model
                code = run.run_planner(strategy, human_model, runs, seed0, params=params,
                                       on_record=on_record)
                if seen:
                    progress.update(1)
                progress.update(runs - len(seen))
                if code != 0:
                    raise RuntimeError(f"task_planner {strategy}/{human_model} exited with "
                                       f"{code}; logs in {out_dir / 'logs'}")
        if not run.wait_recorded(len(run.live_records)):
            print(f"warning: the bag holds {run.recorder.counts} step records, "
                  f"{len(run.live_records)} were received live", file=sys.stderr)
    return bag_episodes(run.bag_path), run.bag_path


# --------------------------------------------------------------------------- extras
def learning_curve(training_csv: Path | None, out_dir: Path) -> Path | None:
    if training_csv is None or not training_csv.exists():
        return None
    from hrc_task_rl.curves import load_episodes, plot

    path = out_dir / "learning_curve.png"
    plot(load_episodes(training_csv), path)
    return path


def summary_table(episodes: list[EpisodeMetrics]) -> str:
    """Failures, replans, contacts and min separation per (human model, strategy)."""
    header = (f"{'human model':<12}{'strategy':<12}{'n':>4}{'failures':>16}{'replans':>16}"
              f"{'picked':>8}{'contacts':>10}{'min sep [m]':>13}")
    lines = [header, "-" * len(header)]
    stats = {m: {(s.human_model, s.strategy): s for s in summarize(episodes, m)}
             for m in ("failures", "replans", "achieved", "contacts")}
    for key in sorted(stats["failures"]):
        f, r = stats["failures"][key], stats["replans"][key]
        group = [e for e in episodes if (e.human_model, e.strategy) == key]
        separation = min(e.min_distance for e in group)
        lines.append(f"{key[0]:<12}{key[1]:<12}{f.n:>4}{f.mean:>9.2f} ±{f.std:>5.2f}"
                     f"{r.mean:>9.2f} ±{r.std:>5.2f}{stats['achieved'][key].mean:>8.2f}"
                     f"{sum(e.contacts for e in group):>10}"
                     f"{separation if math.isfinite(separation) else math.inf:>13.3f}")
    return "\n".join(lines)


def code_version() -> str:
    """The git commit the evaluation ran on, and the package files modified since."""
    import subprocess

    def git(*args: str) -> str:
        result = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True,
                                text=True, check=False)
        return result.stdout.strip()

    head = git("rev-parse", "--short", "HEAD") or "unknown"
    status = git("status", "--porcelain", "--untracked-files=no", "--", "hrc_sim",
                 "hrc_motion", "hrc_task_rl", "hrc_perception")
    dirty = [line.split(maxsplit=1)[1] for line in status.splitlines()]
    return f"code: commit {head}" + (f", modified: {', '.join(dirty)}" if dirty else "")


def make_progress(total: int, enabled: bool = True):
    from tqdm import tqdm

    return tqdm(total=total, unit="episode", disable=not enabled, file=sys.stderr,
                dynamic_ncols=True)


def parse_params(pairs: list[str]) -> dict:
    """["max_steps=20", "goal_check=column"] -> typed dict (int, float, bool or str)."""
    import yaml

    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep:
            raise argparse.ArgumentTypeError(f"expected key=value, got {pair!r}")
        out[key] = yaml.safe_load(value)
    return out


def evaluate(options: argparse.Namespace) -> int:
    out_dir: Path = options.out
    out_dir.mkdir(parents=True, exist_ok=True)
    notes: list[str] = []
    if options.training_csv is None:  # the training log shipped beside the policy
        beside = default_policy().with_name(default_policy().stem + "_episodes.csv")
        options.training_csv = beside if beside.exists() else None
    if options.from_bags or options.from_csv:
        return report_from_records(options, out_dir)
    strategies = list(options.strategies)
    model = str(options.model) if options.model else str(default_policy())
    if "ppo" in strategies and not Path(model).exists():
        strategies.remove("ppo")
        notes.append(f"ppo NOT evaluated: no policy file at {model} (train one, or pass --model)")
        print("[evaluate] " + notes[-1], file=sys.stderr)
    if not strategies:
        print("[evaluate] nothing to evaluate", file=sys.stderr)
        return 1
    notes.append(code_version())
    if "ppo" in strategies:
        import hashlib

        digest = hashlib.sha256(Path(model).read_bytes()).hexdigest()[:16]
        notes.append(f"ppo policy {model} (sha256 {digest}...)")
    params = parse_params(options.param)
    total = options.runs * len(strategies) * len(options.human_models)
    started = time.monotonic()
    # In-process, the tasks' own progress bar (hrc_task_rl.core.parallel.map_chunks) shows.
    progress = make_progress(total, not options.no_progress and options.mode == "graph")
    bag = None
    try:
        if options.mode == "inprocess":
            # The graph mode's motion settings: both modes plan alike, and a seed gives the
            # same episode on every run (a time-budgeted planner and a measured latency
            # charge made two in-process runs of the same seeds differ).
            env_kwargs = {"motion": deterministic_motion()}
            env_kwargs.update({k: params[k] for k in ("num_blocks", "num_to_pick", "max_steps",
                                                      "goal_check", "occupied_hold", "physics")
                               if k in params})
            seeds = [options.seed + k for k in range(options.runs)]
            episodes = run_inprocess(strategies, options.human_models, seeds, env_kwargs,
                                     model, options)
        else:
            episodes, bag = run_graph(strategies, options.human_models, options.runs,
                                      options.seed, out_dir, params, model, options.domain,
                                      progress, perception=options.perception)
    finally:
        progress.close()
    elapsed = time.monotonic() - started
    summary = (f"{options.runs} runs (seeds {options.seed}..{options.seed + options.runs - 1}) "
               f"x {len(strategies)} strategies x {len(options.human_models)} human models, "
               f"mode {options.mode}, planner parameters {params or 'defaults'}, "
               f"motion {deterministic_motion()}; "
               f"{elapsed:.0f} s wall." + (f" Metrics recomputed from the bag {bag}." if bag
                                            else ""))
    write_outputs(options, out_dir, episodes, summary, notes)
    print(f"\n[evaluate] {len(episodes)} episodes in {elapsed:.0f} s"
          + (f"; bag {bag}" if bag else ""))
    return 0


def report_from_records(options: argparse.Namespace, out_dir: Path) -> int:
    """Report on episodes recomputed from recorded bags alone and/or read from episodes CSVs.

    A (strategy, human model) pair found in several sources is taken from the last one (so
    a re-run of one strategy replaces it).
    """
    from hrc_graph_run import bag_episodes
    from hrc_report import read_csv

    sources = [(str(b), bag_episodes(b)) for b in options.from_bags or []]
    sources += [(str(c), read_csv(c)) for c in options.from_csv or []]
    latest: dict[tuple, str] = {}
    for name, rows in sources:
        for e in rows:
            latest[(e.strategy, e.human_model)] = name
    episodes = [e for name, rows in sources for e in rows
                if latest[(e.strategy, e.human_model)] == name]
    if not episodes:
        print("[evaluate] no episodes in the given bags/CSVs", file=sys.stderr)
        return 1
    origin = {}
    for (strategy, model), name in sorted(latest.items()):
        origin.setdefault(name, []).append(f"{strategy}/{model}")
    summary = (f"{len(episodes)} episodes; " + "; ".join(
        f"{', '.join(pairs)} from {name}" for name, pairs in origin.items())
        + (" (metrics recomputed from the bags)." if options.from_bags else "."))
    write_outputs(options, out_dir, episodes, summary, [])
    return 0


def write_outputs(options: argparse.Namespace, out_dir: Path, episodes: list[EpisodeMetrics],
                  summary: str, notes: list[str]) -> None:
    """CSV, report (command, summary, notes, tables, figures) and the optional figures."""
    paths = write_report(episodes, out_dir, reference="ppo",
                         title="hrc evaluation" + ("" if options.from_bags or options.from_csv
                                                   else f" ({options.mode})"))
    extras = []
    curve = learning_curve(options.training_csv, out_dir)
    if curve is not None:
        extras.append(f"Learning curve of the training run {options.training_csv} (Fig. 7):"
                      f"\n\n![learning curve]({curve.name})")
    else:
        notes.append(f"no learning curve: training log {options.training_csv} not found")
    if options.dilemma_png is not None and options.dilemma_png.exists():
        shutil.copyfile(options.dilemma_png, out_dir / "replanning_dilemma.png")
        extras.append(f"Replanning dilemma (Fig. 3), from {options.dilemma_png}:\n\n"
                      "![replanning dilemma](replanning_dilemma.png)")
    else:
        notes.append(f"no replanning-dilemma plot: {options.dilemma_png} not found "
                     "(run bench/replanning_dilemma.py --out ...)")
    command = " ".join(["python launch_scripts/hrc_evaluate.py", *options.argv])
    header = [f"Command: `{command}`", "", summary, "", *[f"- {n}" for n in notes], ""]
    report = paths["report"].read_text().split("\n", 2)
    paths["report"].write_text("\n".join([report[0], "", *header, report[2],
                                          *[e + "\n" for e in extras]]))
    print(summary_table(episodes))
    print(f"\n[evaluate] report {paths['report']}, CSV {paths['csv']}")
    for note in notes:
        print(f"[evaluate] note: {note}")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="evaluate", description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20, help="episodes per strategy and model")
    parser.add_argument("--strategies", nargs="+", choices=STRATEGIES, default=list(STRATEGIES))
    parser.add_argument("--human-models", nargs="+", choices=HUMAN_MODELS,
                        default=list(HUMAN_MODELS))
    parser.add_argument("--seed", type=int, default=1000, help="episode k uses seed + k")
    parser.add_argument("--mode", choices=("graph", "inprocess"), default="graph")
    parser.add_argument("--out", type=Path, default=Path("out/evaluation"))
    parser.add_argument("--model", type=Path, default=None,
                        help="PPO zip (default: the shipped hrc_task_rl policy)")
    parser.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                        help="task_planner parameter (graph) / env keyword (inprocess), "
                             "e.g. --param num_to_pick=6 --param max_steps=20")
    from hrc_task_rl.compare import add_parallel_arguments

    add_parallel_arguments(parser)  # in-process mode
    parser.add_argument("--domain", type=int, default=None,
                        help="ROS_DOMAIN_ID of the graph (default: the environment's)")
    parser.add_argument("--perception", action="store_true",
                        help="graph mode: perception_node in the loop instead of ground truth")
    parser.add_argument("--training-csv", type=Path, default=None,
                        help="episodes.csv of a training run for the learning curve (default: "
                             "<policy>_episodes.csv beside the shipped policy)")
    parser.add_argument("--dilemma-png", type=Path, default=ROOT / "out/replanning_dilemma.png")
    parser.add_argument("--from-bags", type=Path, nargs="+", default=None, metavar="BAG",
                        help="run nothing: recompute the metrics from these bags and report")
    parser.add_argument("--from-csv", type=Path, nargs="+", default=None, metavar="CSV",
                        help="run nothing: report on these episodes.csv files (with --from-bags)")
    parser.add_argument("--no-progress", action="store_true")
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    options = build_parser().parse_args(argv)
    options.argv = argv
    if options.runs < 1:
        build_parser().error("--runs must be >= 1")
    from hrc_task_rl.compare import check_parallel_arguments

    check_parallel_arguments(build_parser(), options)
    return evaluate(options)


if __name__ == "__main__":
    sys.exit(main())
