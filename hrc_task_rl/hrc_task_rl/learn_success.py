"""`learn_success`: train the ``learned`` task planner (:mod:`hrc_task_rl.core.success_model`).

``collect`` runs training episodes on the in-process twin (serially: the lookahead forks the
process) with logical picking as the behaviour and, at every decision, steps every accessible
block once in a copy of the twin: one labelled feature row per block (achieved, replans).
``fit`` fits the model on collected files and writes its JSON.

    python -m hrc_task_rl.learn_success collect --seeds 10000-10099 --out runs/rows.npz \\
        --env-kwargs '{"physics": "kinematic"}'
    python -m hrc_task_rl.learn_success fit runs/rows.npz --out runs/learned.json

Seeds must be training seeds (>= 10000: never a validation or test episode).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from .core.block_features import FEATURE_NAMES, BlockFeatures
from .core.seeds import TRAIN_SEED_START, parse_seeds
from .core.strategies import LogicalStrategy, free_blocks
from .core.success_model import SuccessModel
from .paired import PROTOCOL_MOTION


def collect(seeds: list[int], env_kwargs: dict, progress: bool = True) -> dict[str, np.ndarray]:
    """Labelled rows of the accessible blocks at every decision of the seeds' episodes."""
    from tqdm import tqdm

    from .core.inproc import make_inproc_env
    from .core.lookahead import preview_step

    bad = [s for s in seeds if s < TRAIN_SEED_START]
    if bad:
        raise ValueError(f"collect runs training seeds (>= {TRAIN_SEED_START}) only, got {bad}")
    kwargs = {**env_kwargs, "motion": {**PROTOCOL_MOTION, **env_kwargs.get("motion", {})}}
    env = make_inproc_env(**kwargs)
    out: dict[str, list] = {"rows": [], "achieved": [], "replans": [], "seed": [], "step": []}
    try:
        features = BlockFeatures(env.scene, env.task.max_steps)
        behaviour = LogicalStrategy(env.task.actions, env.goal_check)
        for seed in tqdm(seeds, disable=not progress, desc="episodes"):
            env.reset(seed=seed)
            behaviour.reset(seed)
            features.reset()
            done, step = False, 0
            while not done:
                view = env.planner_view()
                features.observe(view.arms)
                free = free_blocks(view, env.goal_check)
                if free:
                    rows = features.rows(free, view.arms, step)
                    for block, row in zip(free, rows, strict=True):
                        outcome = preview_step(env, env.task.actions.to_action(block.position[:2]))
                        out["rows"].append(row)
                        out["achieved"].append(outcome.achieved)
                        out["replans"].append(outcome.replans)
                        out["seed"].append(seed)
                        out["step"].append(step)
                _, _, terminated, truncated, _ = env.step(behaviour.act(view))
                done, step = terminated or truncated, step + 1
    finally:
        env.close()
    return {"rows": np.array(out["rows"], dtype=np.float64).reshape(-1, len(FEATURE_NAMES)),
            "achieved": np.array(out["achieved"], dtype=bool),
            "replans": np.array(out["replans"], dtype=np.int64),
            "seed": np.array(out["seed"], dtype=np.int64),
            "step": np.array(out["step"], dtype=np.int64)}


def load_rows(paths: list[Path]) -> dict[str, np.ndarray]:
    """The collected files, concatenated (feature names checked)."""
    parts = []
    for path in paths:
        with np.load(path) as data:
            names = tuple(str(n) for n in data["features"])
            if names != FEATURE_NAMES:
                raise ValueError(f"{path}: features {names} are not this code's {FEATURE_NAMES}")
            parts.append({key: data[key] for key in ("rows", "achieved", "replans", "seed")})
    return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="learn_success", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    c = sub.add_parser("collect", help="labelled rows from training episodes")
    c.add_argument("--seeds", required=True, help="training seeds, e.g. 10000-10099")
    c.add_argument("--env-kwargs", type=json.loads, default={},
                   help="in-process env keywords as JSON")
    c.add_argument("--out", type=Path, required=True, help=".npz file to write")
    c.add_argument("--no-progress", action="store_true")
    f = sub.add_parser("fit", help="fit the model on collected rows")
    f.add_argument("data", type=Path, nargs="+", help="collected .npz files")
    f.add_argument("--l2", type=float, default=1e-2, help="L2 weight (standardised inputs)")
    f.add_argument("--min-probability", type=float, default=None,
                   help="the strategy's confidence bar in (0, 1) (module doc of "
                        "core.success_model); default: the most likely block")
    f.add_argument("--out", type=Path, required=True, help="model JSON to write")
    args = parser.parse_args(argv)
    try:
        if args.command == "collect":
            seeds = parse_seeds(args.seeds)
            data = collect(seeds, args.env_kwargs, progress=not args.no_progress)
            args.out.parent.mkdir(parents=True, exist_ok=True)
            np.savez(args.out, features=np.array(FEATURE_NAMES), **data)
            print(f"{len(data['achieved'])} rows from {len(seeds)} episodes "
                  f"({data['achieved'].mean():.1%} achieved) -> {args.out}")
            return 0
        if not (np.isfinite(args.l2) and args.l2 >= 0):
            raise ValueError(f"--l2 must be finite and >= 0, got {args.l2}")
        data = load_rows(args.data)
        seeds = np.unique(data["seed"])
        model = SuccessModel.fit(data["rows"], data["achieved"], l2=args.l2, info={
            "data": [str(p) for p in args.data], "episodes": int(len(seeds)),
            "seeds": f"{int(seeds.min())}-{int(seeds.max())}"}
            ).with_min_probability(args.min_probability)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        model.save(args.out)
        print(f"fitted on {model.info['samples']} rows ({model.info['episodes']} episodes) "
              f"-> {args.out}")
        return 0
    except (ValueError, OSError, KeyError) as exc:
        parser.error(str(exc))
    return 2


if __name__ == "__main__":
    sys.exit(main())
