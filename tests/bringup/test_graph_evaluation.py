"""Episodes through the live graph: metrics from the bag equal the live ones; the sim swapped
for a "third-party driver" reached only through remaps still serves the task planner."""

from __future__ import annotations

import pytest
from hrc_graph_run import STEPS_TOPIC, GraphRun, bag_episodes, bag_step_records
from hrc_metrics import episode_metrics

pytestmark = [pytest.mark.graph, pytest.mark.slow]

SHORT = {"num_blocks": 6, "num_to_pick": 2, "max_steps": 4}
STEP_FIELDS = ("episode", "step", "seed", "strategy", "human_model", "action_x", "action_y",
               "task_id", "goal_collision", "achieved", "replans", "reward", "min_distance",
               "contacts")


def _fields(record) -> tuple:
    return tuple(getattr(record, name) for name in STEP_FIELDS)


def test_metrics_recomputed_from_the_bag_equal_the_live_ones(shm_guard, domain_id, tmp_path):
    with GraphRun(tmp_path, domain_id=domain_id) as run:
        code = run.run_planner("random", "gaussian", episodes=1, seed=11, params=SHORT,
                               timeout=300.0)
        assert code == 0, run.graph.log_dir
        live = list(run.live_records)
        assert run.wait_recorded(len(live)), run.recorder.counts
        counts = dict(run.recorder.counts)
    assert 1 <= len(live) <= SHORT["max_steps"]
    assert [r.step for r in live] == list(range(len(live)))  # nothing lost live
    assert counts["/joint_states"] > 0 and counts["/sim/human_arms"] > 0
    assert counts["/arm_controller/joint_trajectory"] > 0 or not any(r.achieved for r in live)

    from_bag = bag_step_records(run.bag_path)
    assert [_fields(r) for r in from_bag] == [_fields(r) for r in live]
    assert bag_episodes(run.bag_path) == episode_metrics(live)
    (episode,) = bag_episodes(run.bag_path)
    assert (episode.strategy, episode.seed, episode.steps) == ("random", 11, len(live))


# The sim as a third-party driver: its own node name and namespace, every standard name moved
# under /franka; the rest of the graph reaches it only through remaps of the standard names.
DRIVER_NAMES = {
    "/joint_states": "/franka/joint_states",
    "/arm_controller/joint_trajectory": "/franka/arm_controller/joint_trajectory",
    "/gripper/command": "/franka/gripper/command",
    "/clock": "/franka/clock",
    "/camera/image_raw": "/franka/camera/image_raw",
    "/camera/camera_info": "/franka/camera/camera_info",
    "/camera/pose": "/franka/camera/pose",
    "/human/skeleton": "/franka/body_tracking/skeleton",
    "/sim/human_arms": "/franka/human_arms_truth",
    "/sim/tasks": "/franka/tasks_truth",
    "/sim/markers": "/franka/markers",
    "/sim/reset_episode": "/franka/reset_episode",
    "/sim/tick_ack": "/franka/tick_ack",
}


def test_task_planner_completes_an_episode_with_the_sim_swapped_for_a_driver(
        shm_guard, domain_id, tmp_path):
    motion = {k: DRIVER_NAMES[k] for k in ("/joint_states", "/arm_controller/joint_trajectory",
                                           "/gripper/command", "/sim/tick_ack")}
    motion["/perception/human_arms"] = DRIVER_NAMES["/sim/human_arms"]
    motion["/perception/tasks"] = DRIVER_NAMES["/sim/tasks"]
    planner = {k: DRIVER_NAMES[k] for k in ("/sim/reset_episode", "/sim/tasks",
                                            "/sim/human_arms", "/joint_states")}
    topics = {STEPS_TOPIC: "hrc_interfaces/msg/StepRecord"}
    seen = {}
    with GraphRun(tmp_path, domain_id=domain_id, sim_name="franka_driver",
                  sim_namespace="/franka", sim_remaps=DRIVER_NAMES, motion_remaps=motion,
                  planner_remaps=planner, topics=topics) as run:
        node = run._listener.node

        def look(record):  # while the graph is up: who publishes what (the union of what
            # each record saw: the view fills in over the first records)
            seen.setdefault("nodes", set()).update(node.get_node_names_and_namespaces())
            seen["standard"] = max(seen.get("standard", 0),
                                   node.count_publishers("/joint_states"))
            seen["driver"] = max(seen.get("driver", 0),
                                 node.count_publishers("/franka/joint_states"))

        code = run.run_planner("sequential", "static", episodes=1, seed=3, params=SHORT,
                               timeout=300.0, on_record=look)
        records = list(run.live_records)
    assert code == 0
    assert ("franka_driver", "/franka") in seen["nodes"]
    assert not any(name == "sim_node" for name, _ in seen["nodes"])
    assert seen["standard"] == 0 and seen["driver"] == 1
    assert [r.step for r in records] == list(range(len(records)))
    # With the arms held still away from the blocks, the episode picks every block it asks.
    assert sum(r.achieved for r in records) == SHORT["num_to_pick"], [
        (r.task_id, r.goal_collision, r.achieved) for r in records]
