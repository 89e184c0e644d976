"""Ray scaling of the in-process evaluation: episodes/s on 1 and 2 workers in one run.

Measures, on an embedded local Ray (hrc_task_rl.core.parallel):
- Ray's fixed cost: ``init_ray`` + ``ray.shutdown`` of an embedded Ray, in seconds;
- evaluation episodes/s with 1 worker and with 2 workers (the same chunks of the same seeds,
  one session, after a warm-up that starts and warms both worker processes), and their ratio;
- the memory of the Ray processes (RSS sum of every process below this one: GCS, raylet,
  workers, ...) with the workers warm;
- a projection of episodes/s (and of 1000 such episodes' wall time) on N cores.

    python bench/ray_scaling.py                 # 8 episodes per measurement, chunks of 2
    python bench/ray_scaling.py --episodes 16 --chunk 2
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "launch_scripts"))
from hrc_graph_run import DETERMINISTIC_MOTION  # noqa: E402 - the evaluation's settings

SHORT_EPISODE = {"num_blocks": 6, "num_to_pick": 2, "max_steps": 4}


def ray_rss() -> tuple[int, int]:
    """(processes, RSS bytes) below this process: the embedded Ray's."""
    import psutil

    total, count = 0, 0
    for child in psutil.Process().children(recursive=True):
        try:
            total += child.memory_info().rss
            count += 1
        except psutil.Error:
            continue
    return count, total


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=8, help="episodes per measurement")
    parser.add_argument("--chunk", type=int, default=2, help="seeds per task")
    parser.add_argument("--strategy", default="logical")
    parser.add_argument("--seed", type=int, default=3000)
    parser.add_argument("--full-episodes", action="store_true",
                        help="the default episode length (not 6 blocks / 2 picks / 4 steps)")
    args = parser.parse_args(argv)
    import ray
    from hrc_task_rl.compare import evaluate_strategy, seed_chunks
    from hrc_task_rl.core.parallel import init_ray, map_chunks

    env_kwargs = {"motion": dict(DETERMINISTIC_MOTION),
                  **({} if args.full_episodes else SHORT_EPISODE)}

    def chunks(seed0: int) -> list[tuple]:
        seeds = [seed0 + k for k in range(args.episodes)]
        return [(args.strategy, part, env_kwargs, None) for part in seed_chunks(seeds, args.chunk)]

    started = time.perf_counter()
    init_ray(workers=2)
    init_s = time.perf_counter() - started
    started = time.perf_counter()
    ray.shutdown()
    shutdown_s = time.perf_counter() - started

    init_ray(workers=2)
    try:
        map_chunks(evaluate_strategy, chunks(args.seed + 10_000)[:2], workers=2,
                   progress=False)  # warm-up: both workers import and build an env once
        rates = {}
        results = {}
        for workers in (1, 2):
            started = time.perf_counter()
            results[workers] = map_chunks(evaluate_strategy, chunks(args.seed), workers=workers,
                                          progress=False)
            rates[workers] = args.episodes / (time.perf_counter() - started)
        processes, rss = ray_rss()
    finally:
        ray.shutdown()
    if results[1] != results[2]:
        print("error: 1 and 2 workers gave different episodes", file=sys.stderr)
        return 1
    ratio = rates[2] / rates[1]
    efficiency = ratio / 2
    print(f"strategy {args.strategy}, {args.episodes} episodes per measurement, chunks of "
          f"{args.chunk} seeds, env {env_kwargs}")
    print(f"ray init {init_s:.2f} s + shutdown {shutdown_s:.2f} s = {init_s + shutdown_s:.2f} s "
          "(embedded, 2 CPUs, no dashboard, 200 MB object store)")
    print(f"1 worker : {rates[1]:.3f} episodes/s")
    print(f"2 workers: {rates[2]:.3f} episodes/s  ratio {ratio:.2f} (same episodes: yes)")
    print(f"ray processes: {processes}, RSS sum {rss / 2**20:.0f} MiB (workers warm)")
    print("projection, N cores: episodes/s = N x (1-worker rate) x (measured 2-worker "
          f"efficiency {efficiency:.2f}); assumes chunks >= N (work to spread), cores as fast "
          "as these, the driver and GCS not the bottleneck (a task is ~20 ms of Ray overhead "
          "against seconds of episode), plus the fixed cost above once per run")
    for cores in (2, 8, 32, 128):
        rate = cores * rates[1] * efficiency
        minutes = 1000 / rate / 60
        print(f"  N={cores:>3}: {rate:8.2f} episodes/s; 1000 such episodes in {minutes:6.1f} min")
    return 0


if __name__ == "__main__":
    sys.exit(main())
