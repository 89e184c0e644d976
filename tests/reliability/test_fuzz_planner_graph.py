"""Bad input through DDS: the task_planner node (a real process, with sim_node in sync mode and
motion_server) runs an episode while the test peer floods the topics it subscribes —
/sim/tasks, /sim/human_arms, /joint_states — with hypothesis-drawn bad messages next to the
sim's own. They reach motion_server too (ground-truth remaps). Both must drop every one: the
episode's outcomes step for step are those of the undisturbed in-process run of the seed.
"""

from __future__ import annotations

import itertools

import pytest
from determinism_runs import (
    EPISODE,
    GROUND_TRUTH,
    MOTION,
    SIM_PARAMS,
    inprocess_episodes,
    outcomes,
)
from fuzz_inputs import Tally, bad_human_arms, bad_joint_state, bad_task_list
from hypothesis import HealthCheck, given, settings
from sensor_msgs.msg import JointState

from hrc_interfaces.msg import HumanArms, StepRecord, TaskObjectArray

# One rerun: its outcomes are compared with the in-process run, and under heavy load a sync
# run through ROS can still differ (see test_determinism_ros.py); a second failure fails.
pytestmark = [pytest.mark.graph, pytest.mark.slow, pytest.mark.flaky(reruns=1)]

SEED = 11
STRATEGY = "logical"
SAMPLES = 40  # per topic, sent round-robin at 20 Hz for the whole episode


def drawn(strategy, count: int) -> list:
    """``count`` reproducible examples of ``strategy``."""
    examples: list = []

    @settings(max_examples=count, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(value=strategy)
    def collect(value):
        examples.append(value)

    collect()
    return examples


def test_task_planner_ignores_bad_input_during_an_episode(ros_graph, ros_peer):
    ((_, expected),) = inprocess_episodes(STRATEGY, [SEED])
    tally = Tally()
    bad = {"/sim/tasks": (TaskObjectArray, drawn(bad_task_list(), SAMPLES)),
           "/sim/human_arms": (HumanArms, drawn(bad_human_arms(), SAMPLES)),
           "/joint_states": (JointState, drawn(bad_joint_state(), SAMPLES))}
    publishers = {topic: (ros_peer.node.create_publisher(kind, topic, 10),
                          itertools.cycle(messages)) for topic, (kind, messages) in bad.items()}
    for topic, (_, messages) in bad.items():
        for msg in messages:
            tally.add(topic, msg)
    sent = dict.fromkeys(bad, 0)

    def flood() -> None:
        for topic, (publisher, messages) in publishers.items():
            publisher.publish(next(messages))
            sent[topic] += 1

    records = ros_peer.collect(StepRecord, "/task_planner/steps")
    ros_graph.start("hrc_sim", "sim_node", params=SIM_PARAMS)
    ros_graph.start("hrc_motion", "motion_server", params={**MOTION, "arms_wait": 5.0},
                    remaps=GROUND_TRUTH)
    planner = ros_graph.start("hrc_task_rl", "task_planner", params={
        "strategy": STRATEGY, "episodes": 1, "seed": SEED, "source": "sim", **EPISODE})
    timer = ros_peer.node.create_timer(0.05, flood)
    try:
        assert ros_graph.wait_any_exit(timeout=300.0) is planner, planner.log_text()[-3000:]
    finally:
        ros_peer.node.destroy_timer(timer)
    assert planner.poll() == 0, planner.log_text()[-3000:]
    ros_peer.wait_for(lambda: len(records) >= len(expected), 10.0, "the planner's records")
    assert outcomes(records) == outcomes(expected)
    log = planner.log_text()
    for warning in ("dropping task list", "dropping human arms", "dropping /joint_states"):
        assert warning in log, warning
    print(f"\ntask_planner over DDS: sent {sent} during the episode\n" + tally.table())
    assert all(count >= 20 for count in sent.values())
