"""Layering: every core/ (and hrc_domain outside its ros/ shell) imports no ROS, nothing but
hrc_sim imports pybullet, and the robot-side nodes import and construct with pybullet
unimportable."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("hrc_sim", "hrc_motion", "hrc_perception", "hrc_task_rl")
# Pure layers: each package's functional core, and the domain contract all of them share.
PURE_DIRS = (*(ROOT / p / p / "core" for p in PACKAGES), ROOT / "hrc_interfaces" / "hrc_domain")
ROS_MODULES = {"rclpy", "rcl_interfaces", "hrc_interfaces", "geometry_msgs", "sensor_msgs",
               "std_msgs", "std_srvs", "trajectory_msgs", "visualization_msgs", "rosgraph_msgs",
               "builtin_interfaces", "action_msgs", "ament_index_python"}
PYBULLET_MODULES = {"pybullet", "pybullet_data", "pybullet_utils"}
# Everything outside hrc_sim that ships: the other packages and the domain contract.
NON_SIM_DIRS = (*(ROOT / p / p for p in PACKAGES if p != "hrc_sim"),
                ROOT / "hrc_interfaces" / "hrc_domain")


def imports(path: Path) -> list[str]:
    """Absolute module names imported by a file; relative ones as '.'-prefixed names."""
    names = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            names.append("." * node.level + (node.module or ""))
    return names


def python_files(directory: Path) -> list[Path]:
    files = sorted(directory.rglob("*.py"))
    assert files, f"no Python files under {directory}: the layering check would check nothing"
    return files


def test_no_core_and_not_the_domain_contract_imports_ros():
    offenders = []
    for directory in PURE_DIRS:
        # hrc_domain/ros/ is the contract's ROS shell (message conversions, lean entities),
        # as each package's ros/ is its own; nothing in the pure part imports it.
        for path in (p for p in python_files(directory)
                     if "ros" not in p.relative_to(directory).parts):
            for name in imports(path):
                top = name.split(".")[0]
                relative_shell = name.startswith(".") and name.lstrip(".").split(".")[0] == "ros"
                if top in ROS_MODULES or relative_shell or ".ros." in f".{name}.":
                    offenders.append(f"{path.relative_to(ROOT)}: {name}")
    assert not offenders, offenders


def test_only_hrc_sim_imports_pybullet():
    offenders = [f"{path.relative_to(ROOT)}: {name}"
                 for directory in NON_SIM_DIRS for path in python_files(directory)
                 for name in imports(path) if name.split(".")[0] in PYBULLET_MODULES]
    assert not offenders, offenders


ROBOT_SIDE = """
import sys
for name in ("pybullet", "pybullet_data", "pybullet_utils"):
    sys.modules[name] = None  # import pybullet -> ImportError
import rclpy
from hrc_motion.ros.motion_server import MotionServer
from hrc_perception.ros.perception_node import PerceptionNode
from hrc_task_rl.ros.task_planner_node import TaskPlannerNode
rclpy.init(args=["--ros-args", "-p", "task_planner:strategy:=sequential"])
nodes = [MotionServer(), PerceptionNode(), TaskPlannerNode()]
print("constructed", *[node.get_name() for node in nodes])
for node in nodes:
    node.destroy_node()
rclpy.shutdown()
"""


def test_robot_side_nodes_construct_without_pybullet(domain_id):
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain_id)}
    result = subprocess.run([sys.executable, "-c", ROBOT_SIDE], capture_output=True, text=True,
                            timeout=300, env=env)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "constructed motion_server perception_node task_planner" in result.stdout
