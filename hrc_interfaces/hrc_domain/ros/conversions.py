"""Message -> domain conversions that more than one node package needs: pure functions.

Every ``*_from_msg`` validates and raises ValueError with a message saying what is wrong, so a
node can drop the message with a throttled warning.
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time

from hrc_domain.ros import cdr
from hrc_domain.types import Capsule, CapsuleKind, HumanArmsState, Side
from hrc_interfaces.msg import HumanArms


def stamp_seconds(stamp: Time) -> float:
    """builtin_interfaces/Time -> seconds."""
    return seconds(stamp.sec, stamp.nanosec)


def seconds(sec: int, nanosec: int) -> float:
    """A Time's two fields -> seconds."""
    return float(sec) + 1e-9 * float(nanosec)


# A message's side and kind numbers -> the enums (a dict lookup, not an Enum call per field:
# this runs for every capsule of every tick); a number outside them is a KeyError.
_SIDES = {int(side): side for side in Side}
_KINDS = {int(kind): kind for kind in CapsuleKind}


def human_arms_from_msg(msg: HumanArms) -> HumanArmsState:
    """HumanArms -> HumanArmsState (stamp from the header, seconds). Raises ValueError."""
    return human_arms_from_fields(
        msg.header.stamp.sec, msg.header.stamp.nanosec,
        [(c.side, c.kind, (c.start.x, c.start.y, c.start.z, c.end.x, c.end.y, c.end.z,
                           c.radius)) for c in msg.capsules])


def human_arms_from_fields(sec: int, nanosec: int, rows) -> HumanArmsState:
    """HumanArmsState from a HumanArms' stamp and its capsules as rows (side, kind, (start x,
    y, z, end x, y, z, radius)). Raises ValueError naming the bad capsule.

    The rows are checked as one (K, 7) array and the state holds that array's columns
    (`HumanArmsState.of_arrays`): the motion stack reads arrays every control tick, and the
    Capsules are built only when something reads them."""
    try:
        layout = [(_SIDES[row[0]], _KINDS[row[1]]) for row in rows]
        values = np.array([row[2] for row in rows], dtype=np.float64).reshape(-1, 7)
    except (KeyError, ValueError, TypeError):
        values = None
    if (values is None or len(values) != len(rows) or not np.isfinite(values).all()
            or not (values[:, 6] > 0.0).all()):
        _capsules_one_by_one(rows)  # raises, saying which capsule is wrong
        raise ValueError("malformed capsule rows")  # rows the per-capsule checks accept
    return HumanArmsState.of_arrays(seconds(sec, nanosec), [side for side, _ in layout],
                                    [kind for _, kind in layout],
                                    np.ascontiguousarray(values[:, 0:3]),
                                    np.ascontiguousarray(values[:, 3:6]),
                                    np.ascontiguousarray(values[:, 6]))


def read_human_arms(msg: HumanArms | bytes) -> tuple[str, HumanArmsState]:
    """(frame_id, arms) of a HumanArms, given as a message or as its serialized bytes (what a
    ``raw=True`` subscription takes: read by `hrc_domain.ros.cdr` when it can, else by
    rclpy). Raises ValueError."""
    if isinstance(msg, bytes):
        fields = cdr.human_arms_fields(msg)
        if fields is not None:
            sec, nanosec, frame_id, _, rows = fields
            return frame_id, human_arms_from_fields(sec, nanosec, rows)
        msg = cdr.deserialize(msg, HumanArms)
    return msg.header.frame_id, human_arms_from_msg(msg)


def _capsules_one_by_one(rows) -> tuple[Capsule, ...]:
    parsed = []
    for i, (side, kind, numbers) in enumerate(rows):
        try:
            parsed.append(Capsule(side, kind, np.array(numbers[:3], dtype=float),
                                  np.array(numbers[3:6], dtype=float), numbers[6]))
        except ValueError as exc:  # Side/CapsuleKind enum errors are ValueErrors too
            raise ValueError(f"capsule {i}: {exc}") from exc
    return tuple(parsed)
