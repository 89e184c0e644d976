"""Human-arm primitives as arrays: what the collision checks read, passed to them as arguments.

A `HumanObstacles` holds H primitives as (H, 3) start and end points and (H,) radii (metres,
no inflation), and derives what the checks need from them on first use (bounding spheres,
the bounding box, Python floats for the single-configuration check, primitives for FCL). It is
built either from Capsules (`from_capsules`, the values `CollisionModel.set_human_arms` derives)
or from arrays directly (arm_prediction.py's sweeps: no Capsule object per predicted copy).
Its arrays are read-only: a HumanArmsState's arrays (read-only, built once per state) are
held as they are, and numba compiles a kernel once per argument type, in which read-only is
part of the type, so every obstacle array reaching a kernel is of the one kind
`kernels.warm_up` loads.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import NamedTuple

import numpy as np
from hrc_domain.types import Capsule, HumanArmsState


def _read_only(array: np.ndarray) -> np.ndarray:
    """``array``, marked read-only (a view when it is writable: the caller's stays so)."""
    if array.flags.writeable:
        array = array.view()
        array.setflags(write=False)
    return array


class Primitive(NamedTuple):
    """One primitive of a `HumanObstacles` (what the FCL scene reads of a Capsule)."""

    start: np.ndarray
    end: np.ndarray
    radius: float


class HumanObstacles:
    """H human-arm primitives as arrays (see the module doc).

    Args:
        start, end: (H, 3) metres; a sphere has start == end.
        radius: (H,) metres, without inflation.
        capsules: the Capsules these arrays hold, if they came from Capsules (or the
            HumanArmsState holding them, whose Capsules are then read only when asked).
    """

    __slots__ = ("start", "end", "radius", "_capsules", "_centre", "_reach", "_scalar",
                 "_boxes")

    def __init__(self, start: np.ndarray, end: np.ndarray, radius: np.ndarray,
                 capsules: tuple | None = None) -> None:
        self.start = _read_only(np.ascontiguousarray(start, dtype=np.float64).reshape(-1, 3))
        self.end = _read_only(np.ascontiguousarray(end, dtype=np.float64).reshape(-1, 3))
        self.radius = _read_only(np.ascontiguousarray(radius, dtype=np.float64).reshape(-1))
        if not (len(self.start) == len(self.end) == len(self.radius)):
            raise ValueError("start, end and radius must describe the same primitives")
        self._capsules = capsules
        self._centre = self._reach = self._scalar = None
        self._boxes: dict[float, tuple] = {}

    @classmethod
    def from_capsules(cls, arms: Iterable[Capsule] | HumanArmsState) -> HumanObstacles:
        """The primitives of a HumanArmsState or a sequence of Capsules (empty: no human)."""
        if isinstance(arms, HumanArmsState):
            start, end, radius = arms.arrays()  # (the state's arrays, built once)
            return cls(start, end, radius, arms) if len(radius) else EMPTY
        capsules = tuple(arms)
        for capsule in capsules:
            if not isinstance(capsule, Capsule):
                raise TypeError(f"expected hrc_sim Capsule, got {type(capsule).__name__}")
        if not capsules:
            return EMPTY
        return cls(np.array([c.start for c in capsules]), np.array([c.end for c in capsules]),
                   np.array([c.radius for c in capsules]), capsules)

    def __len__(self) -> int:
        return len(self.radius)

    @property
    def capsules(self) -> tuple:
        """The primitives as Capsules (when built from them) or `Primitive`s."""
        if isinstance(self._capsules, HumanArmsState):
            self._capsules = tuple(self._capsules.capsules)
        if self._capsules is None:
            self._capsules = tuple(Primitive(s, e, float(r)) for s, e, r in
                                   zip(self.start, self.end, self.radius, strict=True))
        return self._capsules

    @property
    def centre(self) -> np.ndarray:
        """(H, 3) centres of the primitives' bounding spheres."""
        if self._centre is None:
            self._centre = 0.5 * (self.start + self.end)
        return self._centre

    @property
    def reach(self) -> np.ndarray:
        """(H,) radii of the bounding spheres about `centre` (no inflation)."""
        if self._reach is None:
            self._reach = 0.5 * np.linalg.norm(self.end - self.start, axis=-1) + self.radius
        return self._reach

    @property
    def scalar(self) -> list:
        """[(start tuple, end tuple, radius)] in Python floats (the same values)."""
        if self._scalar is None:
            self._scalar = list(zip(map(tuple, self.start.tolist()),
                                    map(tuple, self.end.tolist()), self.radius.tolist()))
        return self._scalar

    def box(self, inflation: float) -> tuple:
        """(low x, y, z, high x, y, z) of all primitives grown by radius + ``inflation``
        (inverted, infinite, when there are none)."""
        box = self._boxes.get(inflation)
        if box is None:
            if len(self):
                grow = (self.radius + inflation)[:, None]
                low = np.minimum(self.start, self.end) - grow
                high = np.maximum(self.start, self.end) + grow
                box = (*low.min(axis=0), *high.max(axis=0))
            else:
                box = (np.inf, np.inf, np.inf, -np.inf, -np.inf, -np.inf)
            self._boxes[inflation] = box
        return box


EMPTY = HumanObstacles(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), ())


def as_obstacles(arms) -> HumanObstacles:
    """``arms`` (HumanObstacles, HumanArmsState or Capsules) as HumanObstacles."""
    return arms if isinstance(arms, HumanObstacles) else HumanObstacles.from_capsules(arms)
