"""HrcRosEnv (sim_node in sync mode + motion_server, real processes over DDS) and the in-process
HrcEnv give the same per-step outcomes for the same seed and action sequence."""

from __future__ import annotations

import numpy as np
import pytest
from hrc_task_rl.core.inproc import make_inproc_env
from hrc_task_rl.ros.ros_env import HrcRosEnv

pytestmark = [pytest.mark.graph, pytest.mark.slow]

SEED = 4
# Deterministic motion on both sides: an iteration budget and a fixed latency charge.
MOTION = {"planner": "RRTConnect", "planning_iterations": 2000, "latency_charge": "fixed",
          "fixed_latency": 0.1, "seed": 1}
ACTIONS = [np.array(a, dtype=np.float32) for a in
           ((-0.6, -0.6), (0.6, 0.6), (-0.6, 0.6), (0.6, -0.6), (0.0, 0.0))]
ENV = {"num_to_pick": 3, "max_steps": len(ACTIONS), "occupied_hold": 1.0}


def outcomes(env) -> list[tuple]:
    env.reset(seed=SEED)
    rows = []
    for action in ACTIONS:
        _, _, terminated, truncated, info = env.step(action)
        rows.append((info["task_id"], info["goal_collision"], info["achieved"], info["replans"]))
        if terminated or truncated:
            break
    return rows


def test_ros_and_in_process_envs_agree_step_by_step(ros_graph, ros_peer):
    in_process = make_inproc_env(motion=MOTION, **ENV)
    try:
        expected = outcomes(in_process)
    finally:
        in_process.close()

    ros_graph.start("hrc_sim", "sim_node",
                    params={"clock_mode": "sync", "camera_rate": 0.0, "markers_rate": 0.0})
    ros_graph.start("hrc_motion", "motion_server",
                    params={k: v for k, v in MOTION.items()},
                    remaps={"/perception/human_arms": "/sim/human_arms",
                            "/perception/tasks": "/sim/tasks"})
    env = HrcRosEnv(ros_peer.node, timeout=60.0, task_timeout=300.0, **ENV)
    got = outcomes(env)
    assert got == expected, f"ROS {got} != in-process {expected}"
    assert any(row[2] for row in expected), "the action list should achieve at least one task"
