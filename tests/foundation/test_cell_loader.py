"""hrc_domain.scene's cell files: the default cell's values, and every bad file names its key."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from hrc_domain.scene import (
    CELLS_DIR,
    DEFAULT_CELL_FILE,
    CellError,
    SceneConfig,
    default_cell,
    load_cell,
    overhead_camera_pose,
)
from hrc_domain.startup import cell_from_parameter

ROOT = Path(__file__).resolve().parents[2]
GOOD = yaml.safe_load(DEFAULT_CELL_FILE.read_text())


def write_cell(tmp_path: Path, values: dict, name: str = "cell.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(values))
    return path


def test_default_cell_is_the_paper_table():
    cell = default_cell()
    assert cell == load_cell("") == load_cell(None) == load_cell(DEFAULT_CELL_FILE)
    assert cell.workspace_low == (0.30, -0.35) and cell.workspace_high == (0.70, 0.35)
    assert cell.table_center == (0.45, 0.0, -0.02) and cell.table_size == (1.3, 1.4, 0.04)
    assert cell.bin_center == (0.0, -0.55) and cell.bin_size == (0.30, 0.25, 0.12)
    assert cell.block_size == 0.05 and cell.arm_height == 0.10
    assert cell.forearm_length == 0.28 and cell.forearm_radius == 0.045
    assert cell.hand_radius == 0.06 and cell.human_side_x == 1.05


def test_default_cell_overhead_camera_is_the_sims_historic_pose():
    assert overhead_camera_pose(default_cell()) == [
        0.5, 0.0, 1.0, -0.7071067811865476, 0.7071067811865476, 0.0, 0.0]


def test_shipped_cells_load_and_are_installed():
    for path in sorted(CELLS_DIR.glob("*.yaml")):
        assert isinstance(load_cell(path), SceneConfig)
        assert (ROOT / "install/hrc_interfaces/share/hrc_interfaces/cells" / path.name).exists()
    narrow = load_cell(CELLS_DIR / "narrow_table.yaml")
    assert narrow != default_cell() and narrow.bin_center[1] > 0


@pytest.mark.parametrize("key, change, fragment", [
    ("bin_size", None, "missing"),
    ("bin_colour", [1, 0, 0], "unknown key"),
    ("arm_height", math.nan, "finite"),
    ("workspace_low", [0.30, math.inf], "finite"),
    ("workspace_high", [0.30, 0.35], "must exceed workspace_low"),
    ("workspace_high", [0.70, -0.40], "must exceed workspace_low"),
    ("table_size", [1.3, -1.4, 0.04], "> 0"),
    ("bin_size", [0.30, 0.25, 0.0], "> 0"),
    ("block_size", -0.05, "> 0"),
    ("forearm_radius", 0.0, "> 0"),
    ("hand_radius", "big", "expected a number"),
    ("human_side_x", True, "expected a number"),
    ("bin_center", [0.0], "list of 2 numbers"),
    ("table_center", 0.45, "list of 3 numbers"),
])
def test_a_bad_cell_file_names_its_key(tmp_path, key, change, fragment):
    values = dict(GOOD)
    if change is None:
        del values[key]
    else:
        values[key] = change
    path = write_cell(tmp_path, values)
    with pytest.raises(CellError) as error:
        load_cell(path)
    assert error.value.key == key
    assert f"'{key}'" in str(error.value) and fragment in str(error.value)
    assert str(path) in str(error.value)
    with pytest.raises(ValueError, match=f"cell_file .*'{key}'"):
        cell_from_parameter(str(path))


@pytest.mark.parametrize("text, fragment", [
    ("- just\n- a list\n", "mapping"),
    ("workspace_low: [0.3,\n", "not valid YAML"),
])
def test_a_file_that_is_no_cell_is_a_clear_error(tmp_path, text, fragment):
    path = tmp_path / "cell.yaml"
    path.write_text(text)
    with pytest.raises(CellError, match=fragment):
        load_cell(path)
    with pytest.raises(CellError, match="cannot read"):
        load_cell(tmp_path / "absent.yaml")
