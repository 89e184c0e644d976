"""The two hrc_interfaces messages a controller takes every control tick, read from their CDR
bytes: HumanArms and SimSafety.

rclpy turns a taken message into Python objects one nested message at a time (a HumanArms of
four capsules is fifteen objects, each built by its Python constructor), which costs several
times what reading the dozen numbers from the bytes does. These readers take the serialized
message (a subscription created with ``raw=True``) and return the same domain values as
``deserialize_message`` followed by the usual conversion.

Only plain little-endian CDR (XCDR1, the encapsulation rmw_fastrtps writes for these types)
is read here; anything else — another encapsulation, truncated bytes — returns None, and the
caller falls back on rclpy's deserialisation. At import, each reader decodes a probe message
serialized by rclpy and is switched off (always None) unless it reads back exactly what was
written: a changed .msg layout can only make these readers slower, never wrong.
"""

from __future__ import annotations

import struct

from rclpy.serialization import deserialize_message, serialize_message

from hrc_interfaces.msg import ArmCapsule, HumanArms, SimSafety

_LITTLE_ENDIAN_CDR = b"\x00\x01"
_HEADER = struct.Struct("<iII")  # stamp.sec, stamp.nanosec, frame_id length (with its NUL)
_COUNT = struct.Struct("<I")
_CAPSULE_NUMBERS = struct.Struct("<7d")  # start xyz, end xyz, radius
_SAFETY_COUNTS = struct.Struct("<3I")
_SAFETY_DISTANCES = struct.Struct("<2d")
_BODY = 4  # the encapsulation header; CDR alignment counts from the body's first byte


def _align(offset: int, size: int) -> int:
    return offset + (-(offset - _BODY) % size)


def _header(data: bytes) -> tuple[int, int, str, int]:
    """(sec, nanosec, frame_id, offset after the header) of a std_msgs/Header at the start."""
    sec, nanosec, length = _HEADER.unpack_from(data, _BODY)
    start = _BODY + _HEADER.size
    if length < 1 or data[start + length - 1] != 0:
        raise ValueError("bad CDR string")
    return sec, nanosec, data[start:start + length - 1].decode(), start + length


def _human_arms_fields(data: bytes):
    """(sec, nanosec, frame_id, source, [(side, kind, (7 numbers)), ...]) or None."""
    try:
        if data[:2] != _LITTLE_ENDIAN_CDR:
            return None
        sec, nanosec, frame_id, offset = _header(data)
        source = data[offset]
        offset = _align(offset + 1, 4)
        (count,) = _COUNT.unpack_from(data, offset)
        offset += _COUNT.size
        capsules = []
        for _ in range(count):
            side, kind = data[offset], data[offset + 1]
            offset = _align(offset + 2, 8)
            capsules.append((side, kind, _CAPSULE_NUMBERS.unpack_from(data, offset)))
            offset += _CAPSULE_NUMBERS.size
        if offset != len(data) and _align(offset, 4) != len(data):
            return None
        return sec, nanosec, frame_id, source, capsules
    except (IndexError, struct.error, UnicodeDecodeError, ValueError):
        return None


def _sim_safety_fields(data: bytes):
    """(sec, nanosec, frame_id, (tick, episode, episode-tick contacts), (tick, episode
    distances)) or None."""
    try:
        if data[:2] != _LITTLE_ENDIAN_CDR:
            return None
        sec, nanosec, frame_id, offset = _header(data)
        offset = _align(offset, 4)
        counts = _SAFETY_COUNTS.unpack_from(data, offset)
        offset = _align(offset + _SAFETY_COUNTS.size, 8)
        distances = _SAFETY_DISTANCES.unpack_from(data, offset)
        if offset + _SAFETY_DISTANCES.size != len(data):
            return None
        return sec, nanosec, frame_id, counts, distances
    except (IndexError, struct.error, UnicodeDecodeError, ValueError):
        return None


def human_arms_fields(data: bytes):
    """The fields of a serialized HumanArms: (stamp sec, stamp nanosec, frame_id, source,
    [(side, kind, (start x, y, z, end x, y, z, radius)) per capsule]); None when these bytes
    are not read here (then deserialize them with rclpy)."""
    return _human_arms_fields(data) if _HUMAN_ARMS_READABLE else None


def sim_safety_fields(data: bytes):
    """The fields of a serialized SimSafety: (stamp sec, stamp nanosec, frame_id,
    (tick_contacts, episode_contacts, episode_contact_ticks), (tick_min_distance,
    episode_min_distance)); None when these bytes are not read here."""
    return _sim_safety_fields(data) if _SIM_SAFETY_READABLE else None


def deserialize(data: bytes, msg_type):
    """rclpy's deserialisation (the fallback of the readers above)."""
    return deserialize_message(data, msg_type)


def _probe_human_arms() -> bool:
    from geometry_msgs.msg import Point

    msg = HumanArms(source=1, capsules=[
        ArmCapsule(side=k % 2, kind=k // 2, start=Point(x=0.5 + k, y=-0.25 * k, z=1e-3 * k),
                   end=Point(x=1.5 + k, y=0.125, z=-2.0 * k), radius=0.03 + k)
        for k in range(3)])
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = 7, 123456789, "ab"
    expected = (7, 123456789, "ab", 1, [
        (c.side, c.kind, (c.start.x, c.start.y, c.start.z, c.end.x, c.end.y, c.end.z,
                          c.radius)) for c in msg.capsules])
    return _human_arms_fields(serialize_message(msg)) == expected


def _probe_sim_safety() -> bool:
    msg = SimSafety(tick_contacts=3, episode_contacts=5, episode_contact_ticks=9,
                    tick_min_distance=0.25, episode_min_distance=-1.5)
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = 8, 42, "world"
    return _sim_safety_fields(serialize_message(msg)) == (8, 42, "world", (3, 5, 9),
                                                           (0.25, -1.5))


_HUMAN_ARMS_READABLE = _probe_human_arms()
_SIM_SAFETY_READABLE = _probe_sim_safety()
