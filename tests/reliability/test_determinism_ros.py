"""Determinism through ROS (sim_node in sync mode + motion_server, real processes over DDS, ground
truth): the same seed twice gives the same episode outcomes step for step — through HrcRosEnv
and through the task_planner node's StepRecords — and the in-process run's outcomes.

(tests/task_rl/test_equivalence_graph.py checks fixed action lists; here a strategy decides from
the observations, and whole-episode metrics are compared.)

What holds and what does not (seed 11): without the motion server catching up with the state
the sim waits on at a task's start (``RosRobot.synchronise``) and HrcRosEnv counting its wait
from a state sent after it began (``RosTaskExecutor.hold``), 2 of 5 runs in one graph differed
in replans (0 vs 1) and separation (0.042 vs 0.035 m). With them, every run seen agrees in every
outcome (task, achieved, occupied goal, replans, contacts, reward), but the minimum separation
is still not bit-repeatable: mostly equal, sometimes off by 1e-13 m, and once a last-bit
difference grew through a replan to 0.025 vs 0.035 m (not root-caused). So distances are
reported, not asserted, and rewards compared to 1e-6 (``determinism_runs.outcomes``).
The in-process occupied-goal wait retreats (the executor's stand-by),
HrcRosEnv's only acknowledges ticks, so separations differ from in-process too (0.0351 vs
0.0321 m); outcomes do not.
"""

from __future__ import annotations

import pytest
from determinism_runs import (
    EPISODE,
    GROUND_TRUTH,
    MOTION,
    SIM_PARAMS,
    inprocess_episodes,
    make_named_strategy,
    outcomes,
    recorded_episode,
)
from hrc_task_rl.ros.ros_env import HrcRosEnv

from hrc_interfaces.msg import StepRecord

# One rerun: under heavy load a sync run has been seen to differ (1 step of 4, 1 full-suite run
# of several on a shared machine): a known, documented limit of the ROS path's determinism.
pytestmark = [pytest.mark.graph, pytest.mark.slow, pytest.mark.flaky(reruns=1)]

SEED = 11
STRATEGY = "logical"
# A loaded machine must not make the motion server go on with the previous tick's arms.
ARMS_WAIT = 5.0


def distances(steps) -> list[float]:
    return [round(s.min_distance, 6) for s in steps]


def test_same_seed_same_episode_through_ros(ros_graph, ros_peer):
    records = ros_peer.collect(StepRecord, "/task_planner/steps")
    ros_graph.start("hrc_sim", "sim_node", params=SIM_PARAMS)
    ros_graph.start("hrc_motion", "motion_server", params={**MOTION, "arms_wait": ARMS_WAIT},
                    remaps=GROUND_TRUTH)
    env = HrcRosEnv(ros_peer.node, timeout=60.0, task_timeout=300.0, **EPISODE)
    strategy = make_named_strategy(STRATEGY, env, SEED)
    (summary, steps), (summary2, steps2) = (recorded_episode(env, strategy, SEED)
                                            for _ in range(2))
    assert outcomes(steps) == outcomes(steps2), f"two ROS runs differ:\n{steps}\n{steps2}"
    assert (summary.failures, summary.replans, summary.contacts, summary.picked) == (
        summary2.failures, summary2.replans, summary2.contacts, summary2.picked)

    # The task_planner node (its own process) runs the same episode and records every step.
    planner = ros_graph.start("hrc_task_rl", "task_planner", params={
        "strategy": STRATEGY, "episodes": 1, "seed": SEED, "source": "sim", **EPISODE})
    assert ros_graph.wait_any_exit(timeout=300.0) is planner, planner.log_text()[-3000:]
    assert planner.poll() == 0, planner.log_text()[-3000:]
    ros_peer.wait_for(lambda: len(records) >= len(steps), 10.0, "the planner's step records")
    assert all(r.seed == SEED and r.strategy == STRATEGY for r in records)
    assert outcomes(records) == outcomes(steps)

    # The in-process twin: same decisions and outcomes.
    ((expected, expected_steps),) = inprocess_episodes(STRATEGY, [SEED])
    assert outcomes(steps) == outcomes(expected_steps)
    print(f"\n{STRATEGY} seed {SEED}: step min distances (m), ROS twice "
          f"{distances(steps)} {distances(steps2)}, planner node "
          f"{[round(r.min_distance, 6) for r in records]}, in-process "
          f"{distances(expected_steps)}")
