"""The task list kept from per-frame block observations: seen, hidden (kept, with age), gone.

A block not found in a frame is *hidden* when something explains the miss (its marker is under
a human arm, or out of the camera's view) and is then kept indefinitely, unless
``hidden_max_age`` is set. An unexplained miss (the marker should be visible) is also kept as
hidden at first; only after ``gone_after_frames`` consecutive unexplained misses spanning at
least ``gone_after`` seconds is the block *gone* (picked by the robot). A gone block that is
seen again becomes seen again. Frames in which an id was ambiguous (detected twice) leave that
block unchanged.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace
from enum import IntEnum

import numpy as np

from .markers import BlockObservation


class TrackStatus(IntEnum):
    SEEN = 0
    HIDDEN = 1
    GONE = 2


@dataclass(frozen=True)
class TrackedBlock:
    """One block of the task list.

    Attributes:
        id: block / marker id.
        position: (3,) cube centre, robot frame, metres (last observation).
        yaw: radians about the table normal (last observation).
        status: seen in the latest frame, hidden, or gone.
        last_seen: stamp (seconds) of its latest observation.
        unexplained_misses: consecutive frames it should have been visible but was not.
        first_unexplained_miss: stamp of the first of those frames (None without misses).
        hidden_reason: why it is hidden ("" when seen or gone).
    """

    id: int
    position: np.ndarray
    yaw: float
    status: TrackStatus
    last_seen: float
    unexplained_misses: int = 0
    first_unexplained_miss: float | None = None
    hidden_reason: str = ""

    def age(self, now: float) -> float:
        """Seconds since it was last seen."""
        return now - self.last_seen


@dataclass(frozen=True)
class TaskListConfig:
    """Attributes:
        gone_after: seconds of unexplained misses before a block is gone.
        gone_after_frames: consecutive unexplained misses before a block is gone.
        hidden_max_age: seconds a hidden block is kept at most (inf: forever).
    """

    gone_after: float = 1.0
    gone_after_frames: int = 3
    hidden_max_age: float = float("inf")

    def __post_init__(self) -> None:
        if not (np.isfinite(self.gone_after) and self.gone_after >= 0):
            raise ValueError(f"gone_after must be finite and >= 0, got {self.gone_after}")
        if self.gone_after_frames < 1:
            raise ValueError(f"gone_after_frames must be >= 1, got {self.gone_after_frames}")
        if not self.hidden_max_age > 0:
            raise ValueError(f"hidden_max_age must be > 0, got {self.hidden_max_age}")


# Says why a tracked block is not visible in the current frame, or "" if it should be visible.
MissExplainer = Callable[[TrackedBlock], str]


class TaskList:
    """Blocks known so far, updated once per processed image."""

    def __init__(self, config: TaskListConfig | None = None) -> None:
        self.config = config or TaskListConfig()
        self._blocks: dict[int, TrackedBlock] = {}
        self._latest_stamp: float | None = None

    def reset(self) -> None:
        """Forget every block (a new episode, or the clock jumped back)."""
        self._blocks.clear()
        self._latest_stamp = None

    def update(self, stamp: float, observations: Iterable[BlockObservation],
               explain_miss: MissExplainer | None = None,
               ambiguous_ids: Iterable[int] = ()) -> tuple[TrackedBlock, ...]:
        """Fold in one frame taken at ``stamp`` (seconds); returns the whole list by id."""
        if self._latest_stamp is not None and stamp < self._latest_stamp:
            self.reset()
        self._latest_stamp = stamp
        seen = {o.id: o for o in observations}
        ambiguous = set(ambiguous_ids) - set(seen)
        for block_id, observation in seen.items():
            self._blocks[block_id] = TrackedBlock(block_id, np.array(observation.position),
                                                  observation.yaw, TrackStatus.SEEN, stamp)
        for block_id, block in list(self._blocks.items()):
            if block_id in seen or block_id in ambiguous or block.status == TrackStatus.GONE:
                continue
            self._blocks[block_id] = self._missed(block, stamp, explain_miss)
        return self.blocks()

    def _missed(self, block: TrackedBlock, stamp: float,
                explain_miss: MissExplainer | None) -> TrackedBlock:
        reason = explain_miss(block) if explain_miss is not None else ""
        if reason:
            if block.age(stamp) > self.config.hidden_max_age:
                return replace(block, status=TrackStatus.GONE, hidden_reason="")
            return replace(block, status=TrackStatus.HIDDEN, hidden_reason=reason,
                           unexplained_misses=0, first_unexplained_miss=None)
        misses = block.unexplained_misses + 1
        first = block.first_unexplained_miss if block.first_unexplained_miss is not None else stamp
        if (misses >= self.config.gone_after_frames
                and stamp - first >= self.config.gone_after):
            return replace(block, status=TrackStatus.GONE, unexplained_misses=misses,
                           first_unexplained_miss=first, hidden_reason="")
        return replace(block, status=TrackStatus.HIDDEN, unexplained_misses=misses,
                       first_unexplained_miss=first, hidden_reason="not detected")

    def blocks(self) -> tuple[TrackedBlock, ...]:
        """Every block ever seen (gone ones included), by id."""
        return tuple(self._blocks[i] for i in sorted(self._blocks))

    def remaining(self) -> tuple[TrackedBlock, ...]:
        """Blocks still on the table: seen or hidden."""
        return tuple(b for b in self.blocks() if b.status != TrackStatus.GONE)
