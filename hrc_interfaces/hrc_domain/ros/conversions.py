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
    capsules = []
    for i, capsule in enumerate(msg.capsules):
        try:
            capsules.append(Capsule(capsule.side, capsule.kind, _vec(capsule.start),
                                    _vec(capsule.end), capsule.radius))
        except ValueError as exc:  # Side/CapsuleKind enum errors are ValueErrors too
            raise ValueError(f"capsule {i}: {exc}") from exc
    return HumanArmsState(stamp_seconds(msg.header.stamp), tuple(capsules))
