"""The core part of hrc_task_rl imports no ROS (rclpy / hrc_interfaces / messages)."""

from __future__ import annotations

import ast
from pathlib import Path

import hrc_task_rl

CORE = Path(hrc_task_rl.__file__).resolve().parent / "core"
ROS_MODULES = ("rclpy", "hrc_interfaces", "geometry_msgs", "sensor_msgs", "std_msgs",
               "builtin_interfaces")


def test_core_modules_import_no_ros():
    offenders = []
    for path in sorted(CORE.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([alias.name for alias in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            offenders += [f"{path.name}: {n}" for n in names if n.split(".")[0] in ROS_MODULES
                          or n.startswith("hrc_motion.ros") or n.startswith("hrc_sim.ros")]
    assert not offenders, offenders
