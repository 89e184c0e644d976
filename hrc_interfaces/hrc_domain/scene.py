"""Geometry of the HRC table cell (paper section IV-A, Fig. 4), shared by every package.

The Panda base is at the origin on the table top (z = 0 is the table surface). The human
stands across the table at +x and reaches over it. A cell is described by one YAML file
(``cells/panda_table.yaml`` is the paper's); :func:`load_cell` reads and validates it, and
:func:`default_cell` is that file's :class:`SceneConfig`.

    scene = load_cell("my_cell.yaml")   # CellError naming the key on a bad file
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from functools import lru_cache
from pathlib import Path

import numpy as np

CELLS_DIR = Path(__file__).resolve().parent / "cells"
DEFAULT_CELL_FILE = CELLS_DIR / "panda_table.yaml"


class CellError(ValueError):
    """A cell description is invalid; ``key`` names the offending entry."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"cell key '{key}': {message}")
        self.key = key
        self.detail = message


# (field, number of components or 0 for a scalar, must be > 0)
_SHAPES: dict[str, tuple[int, bool]] = {
    "workspace_low": (2, False),
    "workspace_high": (2, False),
    "table_center": (3, False),
    "table_size": (3, True),
    "bin_center": (2, False),
    "bin_size": (3, True),
    "block_size": (0, True),
    "arm_height": (0, False),
    "forearm_length": (0, True),
    "forearm_radius": (0, True),
    "hand_radius": (0, True),
    "human_side_x": (0, False),
}


@dataclass(frozen=True)
class SceneConfig:
    """Dimensions of the cell, metres. Build it with :func:`load_cell` / :func:`default_cell`.

    Attributes:
        workspace_low, workspace_high: (x, y) corners of the table region where blocks lie and
            the human's hands move; the 10×10 observation grid covers exactly this rectangle.
        table_center, table_size: the table box (its top face is at z = 0).
        bin_center: (x, y) of the bin's floor centre; bin_size: (x, y, wall height).
        block_size: edge of the cube blocks.
        arm_height: z of the human forearm axis and hand centre (the paper's fixed height).
        forearm_length, forearm_radius, hand_radius: the cylinder–sphere arm model.
        human_side_x: x of the table edge the arms enter from.
    """

    workspace_low: tuple[float, float]
    workspace_high: tuple[float, float]
    table_center: tuple[float, float, float]
    table_size: tuple[float, float, float]
    bin_center: tuple[float, float]
    bin_size: tuple[float, float, float]
    block_size: float
    arm_height: float
    forearm_length: float
    forearm_radius: float
    hand_radius: float
    human_side_x: float

    def __post_init__(self) -> None:
        for name, (size, positive) in _SHAPES.items():
            value = _checked(name, getattr(self, name), size, positive)
            object.__setattr__(self, name, value)
        low, high = np.asarray(self.workspace_low), np.asarray(self.workspace_high)
        if not np.all(high > low):
            raise CellError(
                "workspace_high",
                f"{self.workspace_high} must exceed workspace_low {self.workspace_low}",
            )

    @property
    def workspace_center(self) -> tuple[float, float]:
        """(x, y) centre of the workspace rectangle."""
        return (0.5 * (self.workspace_low[0] + self.workspace_high[0]),
                0.5 * (self.workspace_low[1] + self.workspace_high[1]))

    def in_workspace(self, xy) -> bool:
        """True when the (2,) point lies inside the workspace rectangle (bounds included)."""
        x, y = (float(v) for v in np.asarray(xy, dtype=float).reshape(2))
        (x_low, y_low), (x_high, y_high) = self.workspace_low, self.workspace_high
        # (Comparisons with NaN are false, and the bounds are finite: no finiteness test.)
        return x_low <= x <= x_high and y_low <= y <= y_high


# The cell's overhead camera: this high above the workspace centre, looking straight down with
# the image top towards the human (+x). The sim renders from it; perception assumes it unless
# given another extrinsic.
OVERHEAD_CAMERA_HEIGHT = 1.0
_DOWN_IMAGE_TOP_PLUS_X = (-math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0)  # (qx, qy, qz, qw)


def overhead_camera_pose(scene: SceneConfig) -> list[float]:
    """[x, y, z, qx, qy, qz, qw] of the overhead camera's optical frame (x right, y down,
    z forward) in the robot base frame."""
    x, y = scene.workspace_center
    return [x, y, OVERHEAD_CAMERA_HEIGHT, *_DOWN_IMAGE_TOP_PLUS_X]


def _checked(name: str, value, size: int, positive: bool):
    """``value`` as a float (size 0) or a tuple of ``size`` floats; CellError naming ``name``."""
    items = [value] if size == 0 else value
    if size and (not isinstance(value, (list, tuple, np.ndarray)) or len(value) != size):
        raise CellError(name, f"expected a list of {size} numbers, got {value!r}")
    numbers = []
    for item in items:
        if isinstance(item, bool) or not isinstance(item, (int, float, np.number)):
            raise CellError(name, f"expected a number, got {item!r}")
        number = float(item)
        if not math.isfinite(number):
            raise CellError(name, f"must be finite, got {number}")
        if positive and number <= 0:
            raise CellError(name, f"must be > 0, got {number}")
        numbers.append(number)
    return numbers[0] if size == 0 else tuple(numbers)


def cell_from_dict(values: dict, source: str = "cell") -> SceneConfig:
    """A validated SceneConfig from a mapping with exactly the SceneConfig keys."""
    if not isinstance(values, dict):
        raise CellError("<root>", f"{source} must be a mapping of keys to values")
    names = {f.name for f in fields(SceneConfig)}
    unknown = sorted(set(values) - names)
    if unknown:
        known = ", ".join(sorted(names))
        raise CellError(str(unknown[0]), f"unknown key in {source} (known: {known})")
    missing = sorted(names - set(values))
    if missing:
        raise CellError(missing[0], f"missing from {source}")
    return SceneConfig(**values)


def load_cell(path: str | Path | None = None) -> SceneConfig:
    """The SceneConfig of a cell YAML file (None or "" = the paper's cell).

    Raises:
        CellError: a missing, unknown or invalid key (the message names it), an unreadable
            file or one that is not a YAML mapping.
    """
    if path in (None, ""):
        return default_cell()
    return _load(str(Path(path).expanduser().resolve()))


def default_cell() -> SceneConfig:
    """The paper's cell (``cells/panda_table.yaml``)."""
    return _load(str(DEFAULT_CELL_FILE))


@lru_cache(maxsize=16)
def _load(path: str) -> SceneConfig:
    import yaml  # noqa: PLC0415 - only the loader needs it

    try:
        text = Path(path).read_text()
    except OSError as error:
        raise CellError("<file>", f"cannot read cell file {path}: {error.strerror}") from None
    try:
        values = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise CellError("<file>", f"{path} is not valid YAML: {error}") from None
    try:
        return cell_from_dict(values, source=path)
    except CellError as error:
        if path in str(error):
            raise
        raise CellError(error.key, f"{error.detail} (in {path})") from None
