"""The colcon install tree has the layout `ros2 run` relies on, for every package."""

from __future__ import annotations

import ast
import os
import subprocess
from pathlib import Path

import pytest
from hrc_graph import find_executable, ros_args

ROOT = Path(__file__).resolve().parents[2]
PYTHON_PACKAGES = ("hrc_sim", "hrc_motion", "hrc_task_rl", "hrc_perception")
ALL_PACKAGES = ("hrc_interfaces", *PYTHON_PACKAGES)


def console_scripts(package: str) -> list[str]:
    """Executable names declared in <package>/setup.py's console_scripts."""
    tree = ast.parse((ROOT / package / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == "console_scripts":
                    return [ast.literal_eval(e).split("=")[0].strip() for e in value.elts]
    return []


@pytest.mark.parametrize("package", ALL_PACKAGES)
def test_ament_index_marker_and_manifest(package):
    prefix = ROOT / "install" / package
    assert (prefix / "share/ament_index/resource_index/packages" / package).is_file()
    assert (prefix / "share" / package / "package.xml").is_file()


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_every_console_script_is_where_ros2_run_looks(package):
    for exe in console_scripts(package):
        path = ROOT / "install" / package / "lib" / package / exe
        assert path.is_file() and os.access(path, os.X_OK), f"{path} missing"
        assert find_executable(package, exe) == path


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_config_files_are_installed(package):
    for config in (ROOT / package / "config").glob("*.yaml"):
        assert (ROOT / "install" / package / "share" / package / "config" / config.name).exists()


def test_interface_package_exports_python_types():
    from hrc_interfaces.action import ExecuteTask
    from hrc_interfaces.msg import StepRecord
    from hrc_interfaces.srv import ResetEpisode

    assert ExecuteTask.Goal().task_id == 0
    assert StepRecord().strategy == ""
    assert ResetEpisode.Response().tasks == []


def test_unknown_package_or_executable_is_a_clear_error():
    with pytest.raises(LookupError, match="package 'no_such_pkg' not found"):
        find_executable("no_such_pkg", "x")
    with pytest.raises(LookupError, match="no executable 'no_such_exe' in package 'hrc_sim'"):
        find_executable("hrc_sim", "no_such_exe")
    result = subprocess.run([str(ROOT / "launch_scripts/ros2run"), "hrc_sim", "no_such_exe"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode != 0
    assert "no executable 'no_such_exe'" in result.stderr


def test_ros_args_match_ros2_run_syntax():
    assert ros_args() == []
    assert ros_args(name="sim", namespace="/driver", params={"rate": 30, "gui": False,
                                                             "xs": [1.0, 2.0]},
                    param_files=["a.yaml"], remaps={"/joint_states": "/driver/joint_states"}) == [
        "--ros-args", "-r", "__node:=sim", "-r", "__ns:=/driver", "--params-file", "a.yaml",
        "-p", "rate:=30", "-p", "gui:=false", "-p", "xs:=[1.0,2.0]",
        "-r", "/joint_states:=/driver/joint_states"]
