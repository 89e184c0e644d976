"""Env steps per second of the task-planning env (each step a full pick-and-drop with re-RRT*).

    python bench/env_step.py            # --quick: 12 steps of the in-process env
    python bench/env_step.py --full     # 60 steps, plus a cProfile breakdown
    python bench/env_step.py --env-kwargs '{"motion": {"planner": "RRTConnect"}}'
    python bench/env_step.py --backend ros   # the same through sim_node + motion_server (DDS)
    python bench/env_step.py --physics both  # dynamic and kinematic World, ratio, CPU split
    python bench/env_step.py --physics both --repeat 5  # median of 5 plain runs per fidelity
    python bench/env_step.py --physics both --against-commit ef9cce8  # this tree vs a revision
    python bench/env_step.py --backend both  # both backends, in one run: ratios of steps/s and CPU
    python bench/env_step.py --backend ros --executor single --motion-executor rclpy
    python bench/env_step.py --backend ros --sim-executor events
    python bench/env_step.py --backend ros --profile-nodes /tmp/prof  # cProfile of each node

Prints a table: steps, wall seconds, steps/s, step time percentiles, reset time, and (with
--profile or --full) where the time goes by function (cumulative seconds). Through ROS it also
prints each node process's CPU seconds; ``--backend both`` then compares the CPU of all
processes with the in-process env's. ``--executor`` is the executor spinning the env's node,
``--motion-executor`` the motion server's and ``--sim-executor`` sim_node's (each started with
that executor in place of its own). ``--physics`` picks the World's fidelity (default: the
env's, dynamic) for every backend; ``--physics both`` compares the fidelities in-process: each
runs on the same workload ``--repeat`` times plain, each run a fresh child process (the
steps per CPU-second figure: their median) and once instrumented for the CPU split into
physics (every PyBullet call), world bookkeeping (the World's own Python), executor (the
per-tick checks and book-keeping of hrc_motion's executor), planning (OMPL), IK, policy (the
strategy's choice) and the rest (env: observation, goal check, reward).
``--against-commit REV`` (with ``--physics``) times this tree against a git revision
instead: every plain run is a child process with its tree's packages first on PYTHONPATH (the
revision exported with ``git archive``), the trees and the fidelities taking turns, and the
ratio of the medians is printed per fidelity.
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import io
import json
import pstats
import sys
import time
from pathlib import Path

import numpy as np

# Executors for the env's node: the project's MultiThreadedExecutor (hrc_motion.ros.executors),
# rclpy's, rclpy's SingleThreadedExecutor and rclpy's experimental EventsExecutor.
ENV_EXECUTORS = ("project", "rclpy", "single", "events")
# The motion server's execute callback blocks for a whole task: only multi-threaded ones fit.
MOTION_EXECUTORS = ("project", "rclpy")
# sim_node spins with rclpy.spin (a SingleThreadedExecutor); "events": rclpy's EventsExecutor.
SIM_EXECUTORS = ("single", "events")

# Each node process runs one of these (python -c): its main(), with the executor swapped in.
NODE_MAINS = {
    ("sim_node", "single"): "import sys, hrc_sim.ros.sim_node as m; sys.exit(m.main())",
    # sim_node's own executor (its services; in realtime mode its ticks too) an EventsExecutor.
    ("sim_node", "events"): "\n".join([
        "import sys, hrc_sim.ros.sim_node as m",
        "from rclpy.experimental import EventsExecutor",
        "spin = m.SimNode.spin",
        "m.SimNode.spin = lambda node, executor=None: spin(node, EventsExecutor(",
        "    context=node.context))",
        "sys.exit(m.main())"]),
    ("motion_server", "project"):
        "import sys, hrc_motion.ros.motion_server as m; sys.exit(m.main())",
    # motion_server's main() with rclpy's MultiThreadedExecutor in place of the project's.
    ("motion_server", "rclpy"):
        "import sys, rclpy.executors, hrc_motion.ros.motion_server as m; "
        "m.MultiThreadedExecutor = rclpy.executors.MultiThreadedExecutor; sys.exit(m.main())",
}


def make_executor(name: str, context):
    from rclpy import executors

    if name == "project":
        from hrc_motion.ros.executors import MultiThreadedExecutor

        return MultiThreadedExecutor(num_threads=4, context=context)
    if name == "rclpy":
        return executors.MultiThreadedExecutor(num_threads=4, context=context)
    if name == "single":
        return executors.SingleThreadedExecutor(context=context)
    if name == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    raise ValueError(f"unknown executor {name!r} (one of {ENV_EXECUTORS})")


@contextlib.contextmanager
def ros_env(env_kwargs: dict, process_cpu: dict | None = None, executor_name: str = "project",
            motion_executor: str = "project", sim_executor: str = "single",
            profile_dir: str | None = None):
    """HrcRosEnv against a sim_node (sync clock) + motion_server graph of its own.

    ``process_cpu`` (if given) receives each node process's CPU seconds at the end; with
    ``profile_dir`` each node runs under bench/node_profile.py and writes
    ``profile_dir/<node>.prof`` when it stops."""
    import os
    import tempfile
    import threading

    import rclpy
    from hrc_task_rl.ros.ros_env import HrcRosEnv

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "launch_scripts"))
    from hrc_graph import Graph, ros_args

    domain = 150 + os.getpid() % 40
    with tempfile.TemporaryDirectory() as logs, Graph(logs, domain_id=domain) as graph:
        sim_params = {"clock_mode": "sync", "camera_rate": 0.0, "markers_rate": 0.0}
        env_kwargs = dict(env_kwargs)
        if "physics" in env_kwargs:  # the World's fidelity is the sim node's, not the env's
            sim_params["physics"] = env_kwargs.pop("physics")
        motion_remaps = {"/perception/human_arms": "/sim/human_arms",
                         "/perception/tasks": "/sim/tasks"}
        processes = {}
        for name, executor_choice, args in (
                ("sim_node", sim_executor, ros_args(params=sim_params)),
                ("motion_server", motion_executor, ros_args(remaps=motion_remaps))):
            if (name, executor_choice) not in NODE_MAINS:
                raise ValueError(f"unknown {name} executor {executor_choice!r}")
            profiler = ([str(Path(__file__).with_name("node_profile.py")),
                         str(Path(profile_dir) / f"{name}.prof")] if profile_dir else [])
            processes[name] = graph.start_command(name, [
                sys.executable, *profiler, "-c", NODE_MAINS[name, executor_choice], *args])
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain)
        node = rclpy.create_node("bench_env_step", context=context)
        executor = make_executor(executor_name, context)
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        try:
            env = HrcRosEnv(node, timeout=60.0, **env_kwargs)
            serving_and_idle(env, processes, timeout=60.0)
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


def serving_and_idle(env, processes: dict, timeout: float) -> None:
    """Wait until the env's servers are up (the motion server offers its actions once its
    stack and compiled kernels are loaded) and the node processes idle: their start-up is
    not the steps' CPU, as the in-process figure starts after ``gym.make``."""
    deadline = time.monotonic() + timeout
    while (missing := env.world.missing() or env.executor.missing()) is not None:
        if time.monotonic() > deadline:
            raise TimeoutError(f"still waiting for {missing} after {timeout:.0f} s")
        time.sleep(0.05)
    before = {name: cpu_seconds(proc.pid) for name, proc in processes.items()}
    while time.monotonic() < deadline:
        time.sleep(0.25)
        now = {name: cpu_seconds(proc.pid) for name, proc in processes.items()}
        if all(now[name] - before[name] < 0.02 for name in now):
            return
        before = now
    # Measured anyway, but the figures then hold some start-up CPU: say so.
    print(f"note: the node processes were still busy after {timeout:.0f} s; their CPU below "
          "includes what they were doing", file=sys.stderr)


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of a running process (Linux /proc)."""
    import os

    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run(env_id: str, env_kwargs: dict, steps: int, seed: int, strategy_name: str,
        backend: str = "inproc", process_cpu: dict | None = None,
        executor_name: str = "project", motion_executor: str = "project",
        sim_executor: str = "single", profile_dir: str | None = None):
    import gymnasium as gym

    import hrc_task_rl  # noqa: F401  (registers the ids)

    if backend == "ros":
        with ros_env(env_kwargs, process_cpu, executor_name, motion_executor,
                     sim_executor, profile_dir) as env:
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
    """Per fidelity: ``args.repeat`` plain runs, each in a child process (`timed_children`:
    steps per CPU-second, their median and range), then one instrumented run of the steps
    each in this process (CPU split)."""
    from evaluation_equivalence import ROOT

    runs = timed_children({"this tree": ROOT}, modes, args)
    cpus = {mode: runs["this tree", mode][0] for mode in modes}
    counts = {mode: runs["this tree", mode][1] for mode in modes}
    import gymnasium as gym

    import hrc_task_rl  # noqa: F401  (registers the ids)

    rows = {}
    for mode in modes:
        # Built outside the split: it times the steps, not the imports and the env's setup.
        env = gym.make(args.env_id, **{**args.env_kwargs, "physics": mode}).unwrapped
        with cpu_split() as split:
            timed_steps(env, args.steps_, args.seed, args.strategy)
        rows[mode] = (*counts[mode], float(np.median(cpus[mode])), dict(split.seconds))
    print(f"env {args.env_id} {args.env_kwargs or ''}  strategy {args.strategy}  seed "
          f"{args.seed}  steps {args.steps_}  plain runs per fidelity {args.repeat}")
    print(f"{'physics':>10}{'steps':>7}{'executed':>10}{'cpu s':>8}{'steps/cpu-s':>13}"
          f"{'range':>14}" + "".join(f"{name:>10}" for name in SECTIONS)
          + "   (cpu s, steps/cpu-s: median of the plain runs; CPU split: % of the "
          "instrumented run)")
    for mode, (steps, executed, cpu, seconds) in rows.items():
        total = sum(seconds.values())
        low, high = steps / max(cpus[mode]), steps / min(cpus[mode])
        print(f"{mode:>10}{steps:>7}{executed:>10}{cpu:>8.2f}{steps / cpu:>13.2f}"
              f"{f'{low:.2f}-{high:.2f}':>14}"
              + "".join(f"{100 * seconds[name] / total:>9.1f}%" for name in SECTIONS))
    for mode, (steps, _, _, seconds) in rows.items():
        print(f"{mode:>10} CPU ms per step: " + ", ".join(
            f"{name} {1000 * seconds[name] / steps:.1f}" for name in SECTIONS))
    if len(rows) == 2:
        (_, a), (_, b) = rows.items()
        print(f"kinematic / dynamic steps per CPU-second: "
              f"{(b[0] / b[2]) / (a[0] / a[2]):.2f}")


def compare_commits(modes: list[str], args) -> None:
    """Steps per CPU-second of this tree and of ``args.against_commit`` per fidelity: the
    median (and range) of ``args.repeat`` plain runs each (`timed_children`)."""
    import tempfile

    from evaluation_equivalence import ROOT, export_revision

    with tempfile.TemporaryDirectory(prefix="hrc_env_step_") as scratch:
        base = Path(scratch)
        export_revision(args.against_commit, base)
        trees = {"this tree": ROOT, args.against_commit: base}
        for tree in trees.values():
            for mode in modes:
                # Untimed: a tree's first run fills its numba cache (compiles in the steps).
                child_run(tree, mode, args)
        runs = timed_children(trees, modes, args)
    print(f"env {args.env_id} {args.env_kwargs or ''}  strategy {args.strategy}  seed "
          f"{args.seed}  steps {args.steps_}  plain runs per tree and fidelity {args.repeat}")
    print(f"{'physics':>10}{'tree':>14}{'executed':>10}{'cpu s':>8}{'steps/cpu-s':>13}"
          f"{'range':>14}   (cpu s, steps/cpu-s: median of the runs)")
    for mode in modes:
        rates = {}
        for name in trees:
            cpus, (steps, executed) = runs[name, mode]
            cpu = float(np.median(cpus))
            rates[name] = steps / cpu
            print(f"{mode:>10}{name:>14}{executed:>10}{cpu:>8.2f}{rates[name]:>13.2f}"
                  f"{f'{steps / max(cpus):.2f}-{steps / min(cpus):.2f}':>14}")
        print(f"{mode:>10} this tree / {args.against_commit}: "
              f"{rates['this tree'] / rates[args.against_commit]:.2f}x steps per CPU-second")


def timed_children(trees: dict, modes: list[str], args) -> dict:
    """{(tree name, fidelity): (CPU seconds of ``args.repeat`` plain runs, (steps, executed))}:
    each run a fresh child process (`child_run`), the trees and the fidelities taking turns
    so all see the same drift of the machine (runs repeated in one process vary more)."""
    cpus: dict[tuple[str, str], list[float]] = {(name, mode): [] for name in trees
                                                 for mode in modes}
    counts = {}
    for _ in range(args.repeat):
        for mode in modes:
            for name, tree in trees.items():
                result = child_run(tree, mode, args)
                cpus[name, mode].append(result["cpu"])
                counts[name, mode] = (result["steps"], result["executed"])  # seeded: fixed
    return {key: (cpus[key], counts[key]) for key in cpus}


def child_run(tree, mode: str, args) -> dict:
    """One plain in-process run in a child process with ``tree``'s packages first on
    PYTHONPATH: {"cpu": s, "steps": n, "executed": n}."""
    import os
    import subprocess

    from evaluation_equivalence import PACKAGE_DIRS

    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(tree / name) for name in PACKAGE_DIRS]
                                        + [env.get("PYTHONPATH", "")])
    command = [sys.executable, __file__, "--plain-run", "--physics", mode,
               "--steps", str(args.steps_), "--seed", str(args.seed), "--strategy",
               args.strategy, "--env-id", args.env_id, "--env-kwargs",
               json.dumps(args.env_kwargs)]
    out = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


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
    parser.add_argument("--backend", choices=("inproc", "ros", "both"), default="inproc")
    parser.add_argument("--repeat", type=int, default=3,
                        help="--physics: plain runs per fidelity (their median is reported)")
    parser.add_argument("--physics", choices=("dynamic", "kinematic", "both"), default=None,
                        help="World fidelity; both: in-process, plain + instrumented (CPU split)")
    parser.add_argument("--against-commit", metavar="REV", default=None,
                        help="--physics: time this tree against git revision REV (child "
                             "processes, taking turns)")
    parser.add_argument("--plain-run", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--executor", choices=ENV_EXECUTORS, default="project",
                        help="executor of the env's node (ROS backend)")
    parser.add_argument("--motion-executor", choices=MOTION_EXECUTORS, default="project",
                        help="executor of the motion server (ROS backend)")
    parser.add_argument("--sim-executor", choices=SIM_EXECUTORS, default="single",
                        help="executor of sim_node (ROS backend)")
    parser.add_argument("--profile-nodes", metavar="DIR", default=None,
                        help="ROS backend: run each node under cProfile (all threads), write "
                             "DIR/<node>.prof and print each node's top functions")
    args = parser.parse_args()
    steps = args.steps or (60 if args.full else 12)
    if args.repeat < 1:
        parser.error("--repeat must be >= 1")
    profile = args.profile or args.full
    if args.plain_run:  # a child of compare_commits: one run, one JSON line
        _, cpu, step_times, _, executed = run(args.env_id, {**args.env_kwargs,
                                                            "physics": args.physics},
                                              steps, args.seed, args.strategy)
        print(json.dumps({"cpu": cpu, "steps": len(step_times), "executed": executed}))
        return
    if args.against_commit:
        if not args.physics or args.backend != "inproc":
            parser.error("--against-commit times in-process runs: give --physics")
        args.steps_ = steps
        compare_commits(["dynamic", "kinematic"] if args.physics == "both" else [args.physics],
                        args)
        return
    if args.physics == "both" or (args.physics and args.backend == "inproc"):
        if args.backend != "inproc":
            parser.error("--physics both compares in-process Worlds (--backend inproc)")
        args.steps_ = steps
        compare_physics(["dynamic", "kinematic"] if args.physics == "both" else [args.physics],
                        args)
        return
    if args.physics:
        args.env_kwargs = {**args.env_kwargs, "physics": args.physics}
    backends = ("inproc", "ros") if args.backend == "both" else (args.backend,)

    rows = {}
    if args.profile_nodes:
        Path(args.profile_nodes).mkdir(parents=True, exist_ok=True)  # the nodes write there
    for backend in backends:
        profiler = cProfile.Profile() if profile else None
        if profiler:
            profiler.enable()
        process_cpu: dict = {}
        rows[backend] = (run(args.env_id, args.env_kwargs, steps, args.seed, args.strategy,
                             backend, process_cpu, args.executor, args.motion_executor,
                             args.sim_executor, args.profile_nodes),
                         process_cpu)
        if profiler:
            profiler.disable()
        print_row(backend, args, *rows[backend])
        if profiler:
            print_profile(profiler)
        if backend == "ros" and args.profile_nodes:
            print_node_profiles(args.profile_nodes, process_cpu)
    if len(rows) == 2:
        (inproc, _), (ros, ros_cpu) = rows["inproc"], rows["ros"]
        inproc_rate, ros_rate = len(inproc[2]) / inproc[0], len(ros[2]) / ros[0]
        ros_total = ros[1] + sum(ros_cpu.values())
        print(f"through ROS / in-process: steps/s {ros_rate:.2f} / {inproc_rate:.2f} = "
              f"{ros_rate / inproc_rate:.2f}x; CPU of all processes {ros_total:.2f} s / "
              f"{inproc[1]:.2f} s = {ros_total / inproc[1]:.2f}x")


def print_row(backend: str, args, result, process_cpu: dict) -> None:
    wall, cpu, step_times, reset_times, executed = result
    env_name = (args.env_id if backend == "inproc" else
                f"HrcRosEnv (sim sync mode; executors: env {args.executor}, "
                f"motion_server {args.motion_executor}, sim_node {args.sim_executor})")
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
              f"{cpu:.2f}, " + ", ".join(f"{k} {v:.2f}" for k, v in process_cpu.items())
              + f"; all {cpu + sum(process_cpu.values()):.2f}")


def print_node_profiles(directory: str, process_cpu: dict, top: int = 25) -> None:
    """Each node's functions by own time (cProfile in all threads: shares, not figures)."""

    for name in process_cpu:
        path = Path(directory) / f"{name}.prof"
        if not path.exists():
            print(f"\n{name}: no profile written ({path})")
            continue
        stream = io.StringIO()
        pstats.Stats(str(path), stream=stream).sort_stats("tottime").print_stats(top)
        print(f"\n{name} (own time, top {top}; {path}):")
        print("\n".join(line for line in stream.getvalue().splitlines()
                        if line.strip() and not line.startswith(("   Ordered", "   List"))))


def print_profile(profiler) -> None:
    stream = io.StringIO()
    stats = pstats.Stats(profiler, stream=stream).sort_stats("cumulative")
    stats.print_stats(r"hrc_|ompl|pybullet|fcl", 25)
    print("\nwhere the time goes (cumulative seconds, top 25 of the project's functions):")
    print("\n".join(line for line in stream.getvalue().splitlines()
                    if line.strip() and not line.startswith(("   Ordered", "   List"))))


if __name__ == "__main__":
    main()
