"""The cluster path for real: a Ray head and a second Ray node started with `ray start` on this
machine; a small evaluation given ``--ray-address`` runs its tasks on both nodes, and a
worker process killed mid-run costs nothing but a retried chunk. Outputs equal the serial
run's byte for byte."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from ray_nodes import task_processes, two_node_cluster

pytestmark = [pytest.mark.ray, pytest.mark.slow]

MOTION = {"planning_iterations": 3000, "latency_charge": "fixed"}  # seed-repeatable
COMPARE = ["--strategies", "logical", "random", "--episodes", "2", "--seed", "31", "--chunk",
           "1", "--env-kwargs", json.dumps({"motion": MOTION, "num_blocks": 6,
                                            "num_to_pick": 2, "max_steps": 4})]


@pytest.fixture(scope="module")
def cluster():
    with two_node_cluster() as (address, nodes):
        yield address, nodes


@pytest.fixture(scope="module")
def serial_csv(tmp_path_factory):
    from hrc_task_rl.compare import main as compare

    path = tmp_path_factory.mktemp("serial") / "episodes.csv"
    assert compare([*COMPARE, "--workers", "1", "--no-progress", "--csv", str(path)]) == 0
    return path.read_bytes()


def compare_on(address: str, csv, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "hrc_task_rl.compare", *COMPARE,
                             "--ray-address", address, "--workers", "2", "--no-progress",
                             "--csv", str(csv), *extra], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def test_tasks_run_on_both_nodes_and_equal_the_serial_run(cluster, serial_csv, tmp_path):
    address, _ = cluster
    run = compare_on(address, tmp_path / "cluster.csv")
    out, err = run.communicate(timeout=600)
    assert run.returncode == 0, err
    assert "4 task(s) ran on 2 node(s)" in err, err
    assert (tmp_path / "cluster.csv").read_bytes() == serial_csv
    assert "logical" in out and "random" in out


def test_a_killed_worker_is_reported_and_its_chunk_retried(cluster, serial_csv, tmp_path):
    address, nodes = cluster
    run = compare_on(address, tmp_path / "killed.csv")
    try:
        deadline = time.monotonic() + 300
        while not (busy := task_processes("_run_chunk", nodes)):
            assert run.poll() is None, run.communicate()[1]
            assert time.monotonic() < deadline, "no task started"
            time.sleep(0.05)
        os.kill(busy[0].pid, signal.SIGKILL)
        out, err = run.communicate(timeout=600)
    finally:
        if run.poll() is None:
            run.kill()
    assert run.returncode == 0, err
    assert "worker died" in err and "retrying it once" in err, err
    assert (tmp_path / "killed.csv").read_bytes() == serial_csv
