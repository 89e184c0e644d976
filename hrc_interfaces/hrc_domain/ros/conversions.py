"""Message -> domain conversions that more than one node package needs: pure functions.

Every ``*_from_msg`` validates and raises ValueError with a message saying what is wrong, so a
node can drop the message with a throttled warning.
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time

from hrc_domain.types import Capsule, HumanArmsState
from hrc_interfaces.msg import HumanArms


def stamp_seconds(stamp: Time) -> float:
    """builtin_interfaces/Time -> seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def _vec(point) -> np.ndarray:
    return np.array([point.x, point.y, point.z], dtype=float)


def human_arms_from_msg(msg: HumanArms) -> HumanArmsState:
    """HumanArms -> HumanArmsState (stamp from the header, seconds). Raises ValueError."""
    capsules = msg.capsules
    try:
        parsed = Capsule.many(
            [capsule.side for capsule in capsules], [capsule.kind for capsule in capsules],
            [(c.start.x, c.start.y, c.start.z) for c in capsules],
            [(c.end.x, c.end.y, c.end.z) for c in capsules],
            [capsule.radius for capsule in capsules])
    except ValueError:
        parsed = _capsules_one_by_one(capsules)  # raises, saying which capsule is wrong
    return HumanArmsState(stamp_seconds(msg.header.stamp), parsed)


def _capsules_one_by_one(capsules) -> tuple[Capsule, ...]:
    parsed = []
    for i, capsule in enumerate(capsules):
        try:
            parsed.append(Capsule(capsule.side, capsule.kind, _vec(capsule.start),
                                  _vec(capsule.end), capsule.radius))
        except ValueError as exc:  # Side/CapsuleKind enum errors are ValueErrors too
            raise ValueError(f"capsule {i}: {exc}") from exc
    return tuple(parsed)
