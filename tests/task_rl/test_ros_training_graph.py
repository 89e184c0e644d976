"""`train --backend ros`: PPO over HrcRosEnv against real sim_node + motion_server processes."""

from __future__ import annotations

import csv
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.graph, pytest.mark.slow]


def test_train_over_ros_completes_and_saves(ros_graph, tmp_path):
    ros_graph.start("hrc_sim", "sim_node",
                    params={"clock_mode": "sync", "camera_rate": 0.0, "markers_rate": 0.0})
    ros_graph.start("hrc_motion", "motion_server",
                    remaps={"/perception/human_arms": "/sim/human_arms",
                            "/perception/tasks": "/sim/tasks"})
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "hrc_task_rl.train", "--backend", "ros", "--out", str(out),
         "--total-steps", "12", "--n-steps", "6", "--batch-size", "3", "--checkpoint-every", "0",
         "--no-progress-bar", "--env-kwargs", '{"num_to_pick": 2, "max_steps": 3}'],
        env=ros_graph.env, capture_output=True, text=True, timeout=500)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (out / "model.zip").is_file()
    with (out / "episodes.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert rows and all(1 <= int(r["steps"]) <= 3 for r in rows)
