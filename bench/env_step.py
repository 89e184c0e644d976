"""Env steps per second of the task-planning env (each step a full pick-and-drop with re-RRT*).

    python bench/env_step.py            # --quick: 12 steps of the in-process env
    python bench/env_step.py --full     # 60 steps, plus a cProfile breakdown
    python bench/env_step.py --env-kwargs '{"motion": {"planner": "RRTConnect"}}'
    python bench/env_step.py --backend ros   # the same through sim_node + motion_server (DDS)
    python bench/env_step.py --physics both  # dynamic and kinematic World, ratio, CPU split

Prints a table: steps, wall seconds, steps/s, step time percentiles, reset time, and (with
--profile or --full) where the time goes by function (cumulative seconds). ``--physics`` picks
the World's fidelity (default: the env's, dynamic); with it, each fidelity is run twice on the
same workload: once plain (the steps per CPU-second figure) and once instrumented for the CPU
split into physics (every PyBullet call), world bookkeeping (the World's own Python), executor
(the per-tick checks and book-keeping of hrc_motion's executor), planning (OMPL), IK, policy
(the strategy's choice) and the rest (env: observation, goal check, reward).
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import io
import json
import pstats
import time

import numpy as np


@contextlib.contextmanager
def ros_env(env_kwargs: dict, process_cpu: dict | None = None):
    """HrcRosEnv against a sim_node (sync clock) + motion_server graph of its own.

    ``process_cpu`` (if given) receives each node process's CPU seconds at the end."""
    import os
    import sys
    import tempfile
    import threading
    from pathlib import Path

    import rclpy
    from hrc_motion.ros.executors import MultiThreadedExecutor
    from hrc_task_rl.ros.ros_env import HrcRosEnv

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "launch_scripts"))
    from hrc_graph import Graph

    domain = 150 + os.getpid() % 40
    with tempfile.TemporaryDirectory() as logs, Graph(logs, domain_id=domain) as graph:
        processes = {"sim_node": graph.start("hrc_sim", "sim_node", params={
            "clock_mode": "sync", "camera_rate": 0.0,
            "markers_rate": 0.0})}
        processes["motion_server"] = graph.start("hrc_motion", "motion_server",
                    remaps={"/perception/human_arms": "/sim/human_arms",
                            "/perception/tasks": "/sim/tasks"})
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain)
        node = rclpy.create_node("bench_env_step", context=context)
        executor = MultiThreadedExecutor(num_threads=4, context=context)
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        try:
            env = HrcRosEnv(node, timeout=60.0, **env_kwargs)
            started = {name: cpu_seconds(proc.pid) for name, proc in processes.items()}
            yield env
        finally:
            if process_cpu is not None:
                process_cpu.update({name: cpu_seconds(proc.pid) - started[name]
                                    for name, proc in processes.items()})
            executor.shutdown(timeout_sec=2.0)
            node.destroy_node()
            rclpy.try_shutdown(context=context)
            spinner.join(timeout=2.0)


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of a running process (Linux /proc)."""
    import os
    from pathlib import Path

    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run(env_id: str, env_kwargs: dict, steps: int, seed: int, strategy_name: str,
        backend: str = "inproc", process_cpu: dict | None = None):
    import gymnasium as gym

    import hrc_task_rl  # noqa: F401  (registers the ids)

    if backend == "ros":
        with ros_env(env_kwargs, process_cpu) as env:
            return timed_steps(env, steps, seed, strategy_name)
    return timed_steps(gym.make(env_id, **env_kwargs).unwrapped, steps, seed, strategy_name)


def timed_steps(env, steps: int, seed: int, strategy_name: str):
    from hrc_task_rl.core.strategies import make_strategy

    strategy = make_strategy(strategy_name, env.task.actions, env.goal_check, seed=seed)
    step_times, reset_times, executed = [], [], 0
    t0, cpu0 = time.perf_counter(), time.process_time()
    episode_seed = seed
    try:
        t = time.perf_counter()
        env.reset(seed=episode_seed)
        reset_times.append(time.perf_counter() - t)
        for _ in range(steps):
            action = strategy.act(env.planner_view())
            t = time.perf_counter()
            _, _, terminated, truncated, info = env.step(action)
            step_times.append(time.perf_counter() - t)
            executed += int(info["task_id"] >= 0)
            if terminated or truncated:
                episode_seed += 1
                t = time.perf_counter()
                env.reset(seed=episode_seed)
                reset_times.append(time.perf_counter() - t)
    finally:
        env.close()
    wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    return wall, cpu, np.array(step_times), np.array(reset_times), executed


SECTIONS = ("physics", "world", "executor", "planning", "ik", "policy", "env")


class CpuSplit:
    """Exclusive process-time per section: a call to a wrapped function charges its own time
    (less that of wrapped calls nested in it) to its section; the rest goes to ``env``."""

    def __init__(self) -> None:
        self.seconds = dict.fromkeys(SECTIONS, 0.0)
        self._stack = ["env"]
        self._mark = time.process_time()

    def wrap(self, function, section: str):
        import functools

        @functools.wraps(function)
        def timed(*args, **kwargs):
            now = time.process_time()
            self.seconds[self._stack[-1]] += now - self._mark
            self._mark = now
            self._stack.append(section)
            try:
                return function(*args, **kwargs)
            finally:
                now = time.process_time()
                self.seconds[self._stack.pop()] += now - self._mark
                self._mark = now

        return timed

    def close(self) -> None:
        now = time.process_time()
        self.seconds[self._stack[-1]] += now - self._mark
        self._mark = now


@contextlib.contextmanager
def cpu_split():
    """Instrument PyBullet, the World, the executor, the planner, the IK and the strategies;
    yields the CpuSplit; restores everything after."""
    import pybullet
    from hrc_motion.core.executor import Executor
    from hrc_motion.core.pick_and_drop import PickAndDrop
    from hrc_motion.core.planner import Planner
    from hrc_sim.core.world import World
    from hrc_task_rl.core import strategies

    split = CpuSplit()
    saved = []

    def patch(owner, name, section):
        saved.append((owner, name, owner.__dict__[name]))
        setattr(owner, name, split.wrap(owner.__dict__[name], section))

    for name, value in list(vars(pybullet).items()):
        if callable(value) and not isinstance(value, type) and not name.startswith("_"):
            patch(pybullet, name, "physics")
    for name, value in list(vars(World).items()):
        if callable(value) and not name.startswith("__"):
            patch(World, name, "world")
    for name in ("move_to", "stand_by"):
        patch(Executor, name, "executor")
    patch(Planner, "plan", "planning")
    patch(PickAndDrop, "_solve", "ik")
    for cls in vars(strategies).values():
        if isinstance(cls, type) and "act" in vars(cls):
            patch(cls, "act", "policy")
    try:
        yield split
    finally:
        split.close()
        for owner, name, value in reversed(saved):
            setattr(owner, name, value)


def compare_physics(modes: list[str], args) -> None:
    """Per fidelity: a plain run (steps per CPU-second), then an instrumented one (CPU split)."""
    rows = {}
    for mode in modes:
        kwargs = {**args.env_kwargs, "physics": mode}
        wall, cpu, step_times, _, executed = run(args.env_id, kwargs, args.steps_, args.seed,
                                                 args.strategy)
        with cpu_split() as split:
            run(args.env_id, kwargs, args.steps_, args.seed, args.strategy)
        rows[mode] = (len(step_times), executed, wall, cpu, dict(split.seconds))
    print(f"env {args.env_id} {args.env_kwargs or ''}  strategy {args.strategy}  seed "
          f"{args.seed}  steps {args.steps_}")
    print(f"{'physics':>10}{'steps':>7}{'executed':>10}{'cpu s':>8}{'steps/cpu-s':>13}"
          + "".join(f"{name:>10}" for name in SECTIONS) + "   (CPU split, % of the "
          "instrumented run)")
    for mode, (steps, executed, _, cpu, seconds) in rows.items():
        total = sum(seconds.values())
        print(f"{mode:>10}{steps:>7}{executed:>10}{cpu:>8.2f}{steps / cpu:>13.2f}"
              + "".join(f"{100 * seconds[name] / total:>9.1f}%" for name in SECTIONS))
    for mode, (steps, _, _, _, seconds) in rows.items():
        print(f"{mode:>10} CPU ms per step: " + ", ".join(
            f"{name} {1000 * seconds[name] / steps:.1f}" for name in SECTIONS))
    if len(rows) == 2:
        (_, a), (_, b) = rows.items()
        print(f"kinematic / dynamic steps per CPU-second: "
              f"{(b[0] / b[3]) / (a[0] / a[3]):.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="12 steps (default)")
    size.add_argument("--full", action="store_true", help="60 steps + profile")
    parser.add_argument("--steps", type=int, default=None)
    parser.add_argument("--env-id", default="HrcTask-v0")
    parser.add_argument("--env-kwargs", type=json.loads, default={})
    parser.add_argument("--strategy", default="random")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--backend", choices=("inproc", "ros"), default="inproc")
    parser.add_argument("--physics", choices=("dynamic", "kinematic", "both"), default=None,
                        help="World fidelity; runs plain + instrumented (CPU split)")
    args = parser.parse_args()
    steps = args.steps or (60 if args.full else 12)
    profile = args.profile or args.full
    if args.physics is not None:
        if args.backend != "inproc":
            parser.error("--physics compares in-process Worlds (--backend inproc)")
        args.steps_ = steps
        compare_physics(["dynamic", "kinematic"] if args.physics == "both" else [args.physics],
                        args)
        return

    profiler = cProfile.Profile() if profile else None
    if profiler:
        profiler.enable()
    process_cpu: dict = {}
    wall, cpu, step_times, reset_times, executed = run(args.env_id, args.env_kwargs, steps,
                                                       args.seed, args.strategy, args.backend,
                                                       process_cpu)
    if profiler:
        profiler.disable()

    env_name = args.env_id if args.backend == "inproc" else "HrcRosEnv (sim sync mode)"
    print(f"env {env_name} {args.env_kwargs or ''}  strategy {args.strategy}  seed {args.seed}")
    # Steps per CPU-second of this process: the per-core figure, robust to a shared machine
    # (wall-clock steps/s drops when other processes take the cores).
    print(f"{'steps':>8}{'executed':>10}{'wall s':>9}{'steps/s':>9}{'cpu s':>8}"
          f"{'steps/cpu-s':>13}{'step p50 s':>12}{'step p90 s':>12}{'step max s':>12}"
          f"{'reset s':>9}")
    print(f"{len(step_times):>8}{executed:>10}{wall:>9.2f}{len(step_times) / wall:>9.2f}"
          f"{cpu:>8.2f}{len(step_times) / cpu:>13.2f}"
          f"{np.percentile(step_times, 50):>12.3f}{np.percentile(step_times, 90):>12.3f}"
          f"{step_times.max():>12.3f}{reset_times.mean():>9.3f}")
    if process_cpu:
        # Node processes: from the env's construction (graph up) to the end of the run.
        print("CPU seconds by process: this env process "
              f"{cpu:.2f}, " + ", ".join(f"{k} {v:.2f}" for k, v in process_cpu.items()))
    if profiler:
        stream = io.StringIO()
        stats = pstats.Stats(profiler, stream=stream).sort_stats("cumulative")
        stats.print_stats(r"hrc_|ompl|pybullet|fcl", 25)
        print("\nwhere the time goes (cumulative seconds, top 25 of the project's functions):")
        print("\n".join(line for line in stream.getvalue().splitlines()
                        if line.strip() and not line.startswith(("   Ordered", "   List"))))


if __name__ == "__main__":
    main()
