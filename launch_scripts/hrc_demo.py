"""`make run`: the graph in simulation with the shipped policy, a short seeded evaluation.

  python launch_scripts/hrc_bringup.py --demo [--out out/demo] [--runs 2] [--quick] ...

Brings up, for each strategy (ppo, random, logical, sequential), a fresh ROS graph — sim_node
(sync clock), motion_server and a task_planner running ``--runs`` seeded episodes — records
every run into one MCAP bag, recomputes the metrics from the bag, prints a summary table
(failures, replans, contacts, min separation per strategy) and writes the CSV, report and
figures (hrc_evaluate's outputs) plus a top-down picture strip of the first episode drawn from
the bag alone. Everything runs on a ROS domain of its own (default 43) and is stopped at the
end. Anything unavailable (no shipped policy yet, a node not installed) is said, not faked.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="hrc_bringup.py --demo", description=__doc__.split(
        "\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "demo")
    parser.add_argument("--runs", type=int, default=3, help="episodes per strategy")
    parser.add_argument("--seed", type=int, default=2000)
    parser.add_argument("--human-model", default="gaussian", choices=("gaussian", "uniform"))
    parser.add_argument("--domain", type=int, default=43, help="ROS_DOMAIN_ID of the demo graph")
    parser.add_argument("--quick", action="store_true",
                        help="shorter episodes (2 picks of 6 blocks, at most 6 steps)")
    options = parser.parse_args(argv)

    from hrc_graph import find_executable

    missing = []
    for package, executable in (("hrc_sim", "sim_node"), ("hrc_motion", "motion_server"),
                                ("hrc_task_rl", "task_planner")):
        try:
            find_executable(package, executable)
        except LookupError as exc:
            missing.append(str(exc))
    if missing:
        print("[demo] cannot run the demo, nodes not installed:\n  " + "\n  ".join(missing))
        return 1

    import shutil

    import hrc_evaluate

    if options.out.exists():  # the bag writer refuses an existing folder: start afresh
        shutil.rmtree(options.out)
    args = ["--mode", "graph", "--runs", str(options.runs), "--seed", str(options.seed),
            "--human-models", options.human_model, "--out", str(options.out),
            "--domain", str(options.domain)]
    if options.quick:
        args += ["--param", "num_blocks=6", "--param", "num_to_pick=2", "--param", "max_steps=6"]
    print(f"[demo] evaluating through the ROS graph (domain {options.domain}): "
          f"{options.runs} episodes per strategy, {options.human_model} human arms, "
          f"seeds from {options.seed}", flush=True)
    started = time.monotonic()
    code = hrc_evaluate.main(args)
    if code != 0:
        return code
    bag = options.out / "bag"
    try:
        from hrc_strip import draw_strip

        strip = draw_strip(bag, options.out / "episode_strip.png")
        print(f"[demo] picture strip of the first episode (from the bag): {strip}")
    except Exception as exc:  # noqa: BLE001 - the strip is a bonus; say why it is missing
        print(f"[demo] no picture strip: {type(exc).__name__}: {exc}")
    print(f"[demo] done in {time.monotonic() - started:.0f} s. Bag: {bag} "
          f"(python launch_scripts/hrc_bag.py info {bag}); report: {options.out / 'report.md'}; "
          f"node logs: {options.out / 'logs'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
