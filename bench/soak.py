"""Soak: many consecutive episodes through the ROS graph; do processes, threads, FastDDS shared
memory or resident memory grow?

Starts sim_node (sync clock, no camera), motion_server (RRTConnect with an iteration budget,
fixed latency charge: cheap and deterministic) and task_planner (a cheap strategy, short
episodes) as separate processes on a claimed test domain, then samples every node every
``--every`` episodes (when the first StepRecord of that episode arrives on
``/task_planner/steps``):

* RSS (MiB) and thread count, from /proc/<pid>/status;
* child processes (every descendant of the node's process);
* FastDDS segments the node maps (/dev/shm files in /proc/<pid>/maps);
* FastDDS files in /dev/shm that appeared since the start, and how many of them are dead
  (no live owner: a leak).

It prints each series first -> last and the growth per episode (least-squares slope over the
samples after the first, which is taken once every node has warmed up).

Run: python bench/soak.py            # 200 episodes, sample every 10
     python bench/soak.py --quick    # 20 episodes, sample every 2
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "launch_scripts"))

from hrc_graph import (  # noqa: E402
    Graph,
    NodeProcess,
    RosPeer,
    claimed_domain,
    dead_fastdds_segments,
    fastdds_segments,
)

from hrc_interfaces.msg import StepRecord  # noqa: E402

GROUND_TRUTH = {"/perception/human_arms": "/sim/human_arms", "/perception/tasks": "/sim/tasks"}


@dataclass(frozen=True)
class ProcessSample:
    """One node process at one instant."""

    rss_mib: float
    threads: int
    children: int
    shm_mapped: int


def _status(pid: int) -> dict[str, str]:
    text = Path(f"/proc/{pid}/status").read_text()
    return dict(line.split(":", 1) for line in text.splitlines() if ":" in line)


def _descendants(pid: int) -> set[int]:
    """Every live descendant of ``pid`` (from the ppid field of /proc/*/stat)."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        # Field 4 is the ppid; the command name (field 2) may contain spaces, so split after ')'.
        parents[int(entry.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {child for child, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


def _shm_mapped(pid: int) -> int:
    """FastDDS files of /dev/shm that ``pid`` maps."""
    names = set()
    for line in Path(f"/proc/{pid}/maps").read_text().splitlines():
        path = line.split(maxsplit=5)[-1] if line.count(" ") >= 5 else ""
        if path.startswith("/dev/shm/") and "fast" in path:
            names.add(path)
    return len(names)


def sample_process(proc: NodeProcess) -> ProcessSample:
    status = _status(proc.pid)
    return ProcessSample(rss_mib=int(status["VmRSS"].split()[0]) / 1024.0,
                         threads=int(status["Threads"]), children=len(_descendants(proc.pid)),
                         shm_mapped=_shm_mapped(proc.pid))


def start_graph(graph: Graph, strategy: str, seed: int) -> dict[str, NodeProcess]:
    motion = graph.start("hrc_motion", "motion_server", params={
        "planner": "RRTConnect", "planning_iterations": 2000, "latency_charge": "fixed"},
        remaps=GROUND_TRUTH)
    sim = graph.start("hrc_sim", "sim_node", params={
        "clock_mode": "sync", "camera_rate": 0.0, "markers_rate": 0.0})
    planner = graph.start("hrc_task_rl", "task_planner", params={
        "strategy": strategy, "episodes": 0, "seed": seed, "num_to_pick": 1,
        "max_steps": 2})
    return {"sim_node": sim, "motion_server": motion, "task_planner": planner}


def slope(episodes: list[int], values: list[float]) -> float:
    """Least-squares growth per episode (0 with fewer than two points)."""
    if len(episodes) < 2:
        return 0.0
    return float(np.polyfit(np.asarray(episodes, float), np.asarray(values, float), 1)[0])


def run(episodes: int, every: int, strategy: str, seed: int, logs: str) -> None:
    shm_before = fastdds_segments()
    started = time.monotonic()
    with claimed_domain() as domain:
        peer = RosPeer(domain, name="soak_peer")
        graph = Graph(logs, domain_id=domain)
        try:
            records = peer.collect(StepRecord, "/task_planner/steps", qos=100)
            # The planner runs until stopped; the last sample is taken at the first step of
            # episode N (N episodes are then done).
            nodes = start_graph(graph, strategy, seed)
            marks = list(range(0, episodes + 1, every))
            if marks[-1] != episodes:
                marks.append(episodes)
            samples: dict[int, dict] = {}
            for mark in marks:
                def reached(mark=mark) -> bool:
                    return bool(records) and records[-1].episode >= mark

                deadline = time.monotonic() + 600.0
                while not reached():
                    dead = [p for p in nodes.values() if p.poll() is not None]
                    if dead or time.monotonic() > deadline:
                        culprit = dead[0] if dead else nodes["task_planner"]
                        raise RuntimeError(f"{culprit.label} stopped before episode {mark}:\n"
                                           f"{culprit.log_text()[-3000:]}")
                    time.sleep(0.05)
                new = fastdds_segments() - shm_before
                samples[mark] = {
                    "nodes": {label: sample_process(p) for label, p in nodes.items()},
                    "shm_new": len(new), "shm_dead": len(dead_fastdds_segments(new)),
                    "wall": time.monotonic() - started,
                }
                print(f"episode {mark:4d}: {samples[mark]['wall']:7.1f} s, "
                      + ", ".join(f"{k} {v.rss_mib:.0f} MiB/{v.threads} thr"
                                  for k, v in samples[mark]["nodes"].items()), flush=True)
            picked = sum(r.achieved for r in records if r.episode < episodes)
            steps = sum(1 for r in records if r.episode < episodes)
        finally:
            codes = graph.stop_all()
            peer.close()
    report(samples, episodes, steps, picked, codes, time.monotonic() - started)


def report(samples: dict[int, dict], episodes: int, steps: int, picked: int, codes: dict,
           wall: float) -> None:
    marks = sorted(samples)
    first = samples[marks[0]]
    print(f"\n{episodes} episodes ({steps} steps, {picked} blocks in the bin) in {wall:.0f} s "
          f"({wall / max(episodes, 1):.1f} s/episode); exit codes {codes}")
    print(f"{'node':<14} {'series':<11} {'first':>9} {'last':>9} {'growth/episode':>15}")
    for label in first["nodes"]:
        for field, unit in (("rss_mib", "MiB"), ("threads", ""), ("children", ""),
                            ("shm_mapped", "")):
            values = [getattr(samples[m]["nodes"][label], field) for m in marks]
            print(f"{label:<14} {field:<11} {values[0]:>9.1f} {values[-1]:>9.1f} "
                  f"{slope(marks[1:], values[1:]):>+12.4f} {unit}")
    for field in ("shm_new", "shm_dead"):
        values = [samples[m][field] for m in marks]
        print(f"{'/dev/shm':<14} {field:<11} {values[0]:>9d} {values[-1]:>9d} "
              f"{slope(marks[1:], values[1:]):>+12.4f}")
    print(f"(growth/episode: least-squares slope over episodes {marks[1] if len(marks) > 1 else 0}"
          f"..{marks[-1]}; the first sample, at episode {marks[0]}, is the warm-up baseline)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--every", type=int, default=10, help="sample every K episodes")
    parser.add_argument("--quick", action="store_true", help="20 episodes, sample every 2")
    parser.add_argument("--strategy", default="logical",
                        choices=("sequential", "random", "logical", "ppo"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--logs", default=None, help="node log folder (default: a new temp dir)")
    args = parser.parse_args()
    episodes, every = (20, 2) if args.quick else (args.episodes, args.every)
    if episodes < 1 or every < 1:
        parser.error("--episodes and --every must be >= 1")
    logs = args.logs or tempfile.mkdtemp(prefix="hrc_soak_")
    print(f"node logs in {logs}")
    run(episodes, every, args.strategy, args.seed, logs)


if __name__ == "__main__":
    main()
