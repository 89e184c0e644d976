"""How long the graph takes to notice each injected fault, with the shipped settings.

Each scenario runs sim_node + motion_server (real processes, fresh claimed domain) and an
HrcRosEnv on a peer node in this process (the env the task planner runs), as in
tests/reliability/test_faults_graph.py, but times what the tests only bound:

* motion_server SIGKILLed mid-task: wall seconds until the env's step returns a fault, with the
  FastDDS default participant lease and with a 2 s lease (tests/reliability/
  fastdds_short_lease.xml), and with a restart right after the kill (default lease); then
  seconds from the restart (or the fault) to the next achieved step;
* sim_node SIGKILLed mid-task: wall seconds until motion_server's "robot not responding"
  result (its state_timeout, default 5 s), and from the restart to the next achieved step;
* the human-arm topic goes quiet (realtime sim, perception stops): sim seconds from the last
  arms to the last new target the motion server sent (max_obstacle_age bounds it) and to the
  robot at rest.

Run: python bench/faults.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "launch_scripts"), str(ROOT / "tests" / "reliability")]

from graph_faults import (  # noqa: E402
    MOVING,
    ArmsRelay,
    RobotRecorder,
    action_for,
    clear_block,
    make_env,
    start_motion,
    start_sim,
    use_short_lease,
)
from hrc_graph import Graph, RosPeer, claimed_domain  # noqa: E402

TIMEOUT = 120.0


class Scenario:
    """A fresh graph and peer on a claimed domain (a context manager)."""

    def __enter__(self):
        self._domain = claimed_domain()
        domain = self._domain.__enter__()
        self.graph = Graph(tempfile.mkdtemp(prefix="hrc_faults_"), domain_id=domain)
        self.peer = RosPeer(domain, name="faults_peer")
        return self

    def __exit__(self, *exc):
        self.graph.stop_all()
        self.peer.close()
        self._domain.__exit__(*exc)


def _kill_when_moving(peer, robot, node, work, then=None):
    """Run ``work()`` in a thread, SIGKILL ``node`` once the robot moves (then call
    ``then()``, e.g. a restart); (result, seconds from the kill to the result)."""
    with ThreadPoolExecutor(1) as pool:
        future = pool.submit(work)
        peer.wait_for(lambda: len(robot.commands) >= MOVING or future.done(), TIMEOUT,
                      "the robot moving")
        if future.done():
            raise RuntimeError("the task ended before the fault was injected")
        node.kill()
        killed = time.monotonic()
        if then is not None:
            then()
        result = future.result(timeout=TIMEOUT)
    return result, time.monotonic() - killed


def _next_step_seconds(env, seed: int) -> float:
    start = time.monotonic()
    env.reset(seed=seed)
    _, _, _, _, info = env.step(action_for(env, clear_block(env)))
    if not info["achieved"]:
        raise RuntimeError(f"the step after the restart did not succeed: {info}")
    return time.monotonic() - start


def motion_server_kill(short_lease: bool, restart_at_once: bool = False) -> dict:
    with Scenario() as s:
        if short_lease:
            use_short_lease(s.graph)
        robot = RobotRecorder(s.peer)
        motion = start_motion(s.graph)
        start_sim(s.graph)
        env = make_env(s.peer.node)
        env.reset(seed=4)

        def restart() -> None:
            start_motion(s.graph, label="motion_server_restarted")

        step, detect = _kill_when_moving(
            s.peer, robot, motion, lambda: env.step(action_for(env, clear_block(env))),
            then=restart if restart_at_once else None)
        if not step[4]["executor_fault"]:
            raise RuntimeError(f"the step was not marked a fault: {step[4]}")
        if not restart_at_once:
            restart()
        return {"detect_s": detect, "resume_s": _next_step_seconds(env, 5)}


def sim_kill() -> dict:
    with Scenario() as s:
        robot = RobotRecorder(s.peer)
        start_motion(s.graph)
        sim = start_sim(s.graph)
        env = make_env(s.peer.node)
        env.reset(seed=4)
        outcome, detect = _kill_when_moving(
            s.peer, robot, sim, lambda: env.executor.execute(clear_block(env)))
        if not outcome.fault:
            raise RuntimeError(f"the outcome was not a fault: {outcome}")
        start_sim(s.graph, label="sim_node_restarted")
        return {"detect_s": detect, "resume_s": _next_step_seconds(env, 6)}


def perception_silence(max_age: float = 0.5, silent: float = 3.0) -> dict:
    with Scenario() as s:
        relay = ArmsRelay(s.peer)
        robot = RobotRecorder(s.peer)
        start_motion(s.graph, arms_topic="/test/human_arms", max_obstacle_age=max_age)
        start_sim(s.graph, clock_mode="realtime")
        env = make_env(s.peer.node)
        env.reset(seed=4)
        with ThreadPoolExecutor(1) as pool:
            task = pool.submit(env.executor.execute, clear_block(env))
            s.peer.wait_for(lambda: len(robot.commands) >= MOVING, TIMEOUT, "the robot moving")
            first = len(robot.commands)
            t_last = relay.stop()
            s.peer.wait_for(lambda: robot.now() >= t_last + silent, TIMEOUT, "silence")
            back = len(robot.commands)
            relay.resume()
            outcome = task.result(timeout=TIMEOUT)
        new = robot.new_targets(first, back)
        moved = [robot.command_stamps[first + i] for i, flag in enumerate(new) if flag]
        last_target = (max(moved) - t_last) if moved else 0.0
        window = [(t, q) for t, q in robot.states if t_last <= t <= t_last + silent]
        rest = next((t for t, q in window
                     if all(abs(q2 - q).max() < 1e-3 for t2, q2 in window if t2 >= t)),
                    t_last + silent)
        return {"last_target_s": last_target, "at_rest_s": rest - t_last,
                "holds": len(new) - len(moved), "resumed": float(outcome.achieved)}


def summary(runs: list[dict], key: str) -> str:
    values = [r[key] for r in runs]
    if len(values) == 1:
        return f"{values[0]:.2f}"
    return f"{statistics.median(values):.2f} (min {min(values):.2f}, max {max(values):.2f})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=1, help="runs per scenario")
    args = parser.parse_args()
    rows = []
    for label, run in (
            ("motion_server killed, default lease", lambda: motion_server_kill(False)),
            ("motion_server killed, 2 s lease", lambda: motion_server_kill(True)),
            ("motion_server killed + restarted at once",
             lambda: motion_server_kill(False, restart_at_once=True)),
            ("sim_node killed (state_timeout 5 s)", sim_kill),
            ("perception silent (max_obstacle_age 0.5 s)", perception_silence)):
        runs = [run() for _ in range(args.repeat)]
        rows.append((label, runs))
        print(f"{label}: {runs}", flush=True)
    print(f"\n{'fault':<44} {'measure':<16} value (seconds, holds: count; median of "
          f"{args.repeat})")
    for label, runs in rows:
        for key in runs[0]:
            print(f"{label:<44} {key:<16} {summary(runs, key)}")


if __name__ == "__main__":
    main()
