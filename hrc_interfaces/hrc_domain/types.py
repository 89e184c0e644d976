"""Plain data passed between the layers of the stack (no rclpy, no pybullet).

Frames: everything is in the robot base frame ("world" in the sim; the Panda base sits at the
origin on the table top, z up, +x towards the human), metres and radians.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np


class Side(IntEnum):
    """Which human arm. Values equal hrc_interfaces/ArmCapsule SIDE_*."""

    LEFT = 0
    RIGHT = 1


class CapsuleKind(IntEnum):
    """Values equal hrc_interfaces/ArmCapsule KIND_*."""

    CYLINDER = 0
    SPHERE = 1


class BlockState(IntEnum):
    """Values equal hrc_interfaces/TaskObject STATE_*."""

    ON_TABLE = 0
    HELD = 1
    IN_BIN = 2


def _vec3(value) -> np.ndarray:
    array = np.asarray(value, dtype=np.float64).reshape(3)
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class Capsule:
    """One human-arm primitive.

    A cylinder is the swept sphere of ``radius`` along the segment start→end (a capsule:
    conservative for a flat-ended forearm); a sphere has start == end.

    Attributes:
        side: which arm.
        kind: cylinder (forearm, elbow→wrist) or sphere (hand).
        start: (3,) float64, metres. Cylinder elbow end, or sphere centre.
        end: (3,) float64, metres. Cylinder wrist end, or equal to start for a sphere.
        radius: metres, without safety inflation.
    """

    side: Side
    kind: CapsuleKind
    start: np.ndarray
    end: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "side", Side(self.side))
        object.__setattr__(self, "kind", CapsuleKind(self.kind))
        object.__setattr__(self, "start", _vec3(self.start))
        object.__setattr__(self, "end", _vec3(self.end))
        object.__setattr__(self, "radius", float(self.radius))
        if not (np.isfinite(self.start).all() and np.isfinite(self.end).all()):
            raise ValueError("Capsule end points must be finite")
        if not np.isfinite(self.radius) or self.radius <= 0.0:
            raise ValueError(f"Capsule radius must be finite and > 0, got {self.radius}")

    @classmethod
    def from_trusted(cls, side: Side, kind: CapsuleKind, start: np.ndarray, end: np.ndarray,
                     radius: float) -> Capsule:
        """A Capsule from values its caller guarantees valid (a Side, a CapsuleKind, finite
        (3,) float64 arrays, a float radius > 0), without re-validating them: the simulator
        builds four every control tick from poses it checked. The arrays are kept as
        read-only views."""
        capsule = object.__new__(cls)
        setter = object.__setattr__
        setter(capsule, "side", side)
        setter(capsule, "kind", kind)
        for name, value in (("start", start), ("end", end)):
            view = value.view()
            view.setflags(write=False)
            setter(capsule, name, view)
        setter(capsule, "radius", radius)
        return capsule

    def moved(self, start_shift: np.ndarray, end_shift: np.ndarray) -> Capsule:
        """This primitive with its start and end shifted by the (3,) displacements (metres).

        Side, kind and radius are this one's, already validated, so only the new end points
        are checked (the arm prediction builds dozens of these every control tick)."""
        start, end = self.start + start_shift, self.end + end_shift
        if not (np.isfinite(start).all() and np.isfinite(end).all()):
            raise ValueError("Capsule end points must be finite")
        start.setflags(write=False)
        end.setflags(write=False)
        return self._with_ends(start, end)

    def moved_many(self, start_shifts: np.ndarray, end_shifts: np.ndarray
                   ) -> tuple[Capsule, ...]:
        """`moved` by each row of the (K, 3) displacements (metres), checked in one call:
        the same end points (``start + start_shifts[k]``, element-wise) as K `moved`."""
        starts, ends = self.start + start_shifts, self.end + end_shifts
        if not (np.isfinite(starts).all() and np.isfinite(ends).all()):
            raise ValueError("Capsule end points must be finite")
        starts.setflags(write=False)
        ends.setflags(write=False)
        return tuple(self._with_ends(start, end) for start, end in zip(starts, ends))

    def _with_ends(self, start: np.ndarray, end: np.ndarray) -> Capsule:
        """This primitive with the given (read-only, finite) end points, unvalidated."""
        moved = object.__new__(Capsule)
        setter = object.__setattr__
        setter(moved, "side", self.side)
        setter(moved, "kind", self.kind)
        setter(moved, "start", start)
        setter(moved, "end", end)
        setter(moved, "radius", self.radius)
        return moved


@dataclass(frozen=True)
class HumanArmsState:
    """The human's arms at one instant.

    Attributes:
        stamp: seconds (sim time, or ROS time of the observation).
        capsules: the primitives, typically per side one cylinder and one sphere.
    """

    stamp: float
    capsules: tuple[Capsule, ...] = field(default_factory=tuple)

    @staticmethod
    def of_arrays(stamp: float, sides, kinds, starts: np.ndarray, ends: np.ndarray,
                  radii: np.ndarray) -> HumanArmsState:
        """A state from values its caller guarantees valid (H Sides and CapsuleKinds,
        finite (H, 3) float64 starts and ends, (H,) float64 radii > 0), without
        re-validating them: the simulator builds one every control tick from keypoints it
        checked. `arrays` returns the arrays (made read-only); the Capsules (read-only
        views of their rows) are built when ``capsules`` is first read, which the motion
        stack's per-tick path does not do."""
        for array in (starts, ends, radii):
            array.setflags(write=False)
        state = object.__new__(_ArraysArmsState)
        setter = object.__setattr__
        setter(state, "stamp", stamp)
        setter(state, "_arrays", (starts, ends, radii))
        setter(state, "_layout", tuple(zip(sides, kinds, strict=True)))
        return state

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(H, 3) starts, (H, 3) ends and (H,) radii of the capsules, float64 metres,
        read-only: built once per state (the motion stack reads them every control tick).
        Raises TypeError if a primitive is not a Capsule."""
        arrays = self.__dict__.get("_arrays")
        if arrays is None:
            for capsule in self.capsules:
                if not isinstance(capsule, Capsule):
                    raise TypeError(f"expected hrc_sim Capsule, got {type(capsule).__name__}")
            arrays = (np.array([c.start for c in self.capsules], dtype=np.float64).reshape(-1, 3),
                      np.array([c.end for c in self.capsules], dtype=np.float64).reshape(-1, 3),
                      np.array([c.radius for c in self.capsules], dtype=np.float64))
            for array in arrays:
                array.setflags(write=False)
            object.__setattr__(self, "_arrays", arrays)
        return arrays

    def layout(self) -> tuple[tuple[Side, CapsuleKind], ...]:
        """(side, kind) of each capsule, in order (built once per state)."""
        layout = self.__dict__.get("_layout")
        if layout is None:
            layout = tuple((c.side, c.kind) for c in self.capsules)
            object.__setattr__(self, "_layout", layout)
        return layout

    def hand_xy(self, side: Side) -> np.ndarray | None:
        """(2,) table-plane position of that side's hand sphere, or None if absent."""
        for capsule in self.capsules:
            if capsule.side == side and capsule.kind == CapsuleKind.SPHERE:
                return np.array(capsule.start[:2])
        return None


class _ArraysArmsState(HumanArmsState):
    """A HumanArmsState made by `HumanArmsState.of_arrays`: its Capsules are built from
    the arrays when first read."""

    @property
    def capsules(self) -> tuple[Capsule, ...]:
        capsules = self.__dict__.get("_capsules")
        if capsules is None:
            starts, ends, radii = self._arrays
            capsules = tuple(Capsule.from_trusted(side, kind, start, end, radius)
                             for (side, kind), start, end, radius
                             in zip(self._layout, starts, ends, radii.tolist(), strict=True))
            object.__setattr__(self, "_capsules", capsules)
        return capsules


@dataclass(frozen=True)
class Block:
    """One task object (a ~5 cm cube carrying ArUco marker ``id`` on its top face).

    Attributes:
        id: block id, equal to its marker id.
        position: (3,) float64, metres, the cube's centre.
        yaw: rotation about z, radians.
        state: on table, held or in the bin.
    """

    id: int
    position: np.ndarray
    yaw: float = 0.0
    state: BlockState = BlockState.ON_TABLE

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _vec3(self.position))
        object.__setattr__(self, "state", BlockState(self.state))
