"""A bad node parameter or cell file stops the node at start-up: exit code 2 and one line naming
the key, no traceback — run as a user would (the install tree's executables, --ros-args)."""

from __future__ import annotations

import time

import pytest
import yaml
from hrc_domain.scene import DEFAULT_CELL_FILE

pytestmark = pytest.mark.graph

NODES = {"sim_node": "hrc_sim", "motion_server": "hrc_motion",
         "perception_node": "hrc_perception", "task_planner": "hrc_task_rl"}

# (executable, parameters, text the error must contain)
BAD_PARAMETERS = [
    ("motion_server", {"planner": "Foo"}, "planner 'Foo'"),
    ("motion_server", {"inflation": -1.0}, "inflation"),
    ("motion_server", {"inflation": "wide"}, "parameter 'inflation'"),
    ("motion_server", {"lookahead": 0}, "lookahead"),
    ("motion_server", {"control_rate": 0.0}, "control_rate"),
    ("motion_server", {"task_wait": -1.0}, "task_wait"),
    ("motion_server", {"marker_every": 0}, "marker_every"),
    ("perception_node", {"tasks.region_low": [0.3]}, "tasks.region_low"),
    ("perception_node", {"camera.max_info_age": -1.0}, "camera.max_info_age"),
    ("perception_node", {"tasks.republish_period": -1.0}, "tasks.republish_period"),
    ("sim_node", {"clock_mode": "fast"}, "clock_mode"),
    ("task_planner", {"strategy": "greedy"}, "strategy"),
]


def exit_and_log(graph, procs, timeout: float = 90.0) -> list[tuple[int | None, str]]:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and any(p.poll() is None for p in procs):
        time.sleep(0.05)
    return [(p.poll(), p.log_text()) for p in procs]


def assert_usage_error(code, log, fragment):
    assert code == 2, log[-2000:]
    assert fragment in log, log[-2000:]
    assert "bad configuration" in log and "Traceback" not in log, log[-2000:]


def test_bad_node_parameters_exit_2_naming_the_parameter(ros_graph):
    procs = [ros_graph.start(NODES[exe], exe, label=f"{exe}_{k}", params=params)
             for k, (exe, params, _) in enumerate(BAD_PARAMETERS)]
    for (code, log), (_, _, fragment) in zip(exit_and_log(ros_graph, procs), BAD_PARAMETERS):
        assert_usage_error(code, log, fragment)


@pytest.mark.parametrize("key, value", [("bin_size", [0.3, -0.25, 0.12]),
                                        ("workspace_high", [0.2, 0.35])])
def test_a_bad_cell_file_stops_every_node_naming_the_key(ros_graph, tmp_path, key, value):
    cell = yaml.safe_load(DEFAULT_CELL_FILE.read_text())
    cell[key] = value
    path = tmp_path / "bad_cell.yaml"
    path.write_text(yaml.safe_dump(cell))
    procs = [ros_graph.start(package, exe, params={"cell_file": str(path)})
             for exe, package in NODES.items()]
    for code, log in exit_and_log(ros_graph, procs):
        assert_usage_error(code, log, f"cell key '{key}'")
        assert "cell_file" in log and str(path) in log


def test_a_missing_cell_file_stops_the_node(ros_graph, tmp_path):
    proc = ros_graph.start("hrc_sim", "sim_node", params={"cell_file": str(tmp_path / "no.yaml")})
    [(code, log)] = exit_and_log(ros_graph, [proc])
    assert_usage_error(code, log, "cannot read cell file")
