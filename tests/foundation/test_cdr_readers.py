"""hrc_domain.ros.cdr reads the serialized HumanArms and SimSafety exactly as rclpy does."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from geometry_msgs.msg import Point
from hrc_domain.ros import cdr
from hrc_domain.ros.conversions import human_arms_from_msg, read_human_arms
from rclpy.serialization import deserialize_message, serialize_message

from hrc_interfaces.msg import ArmCapsule, HumanArms, SimSafety

SPECIAL = [0.0, -0.0, math.inf, -math.inf, math.nan, 1e-300, -1e300]


def number(rng: random.Random) -> float:
    return rng.choice(SPECIAL) if rng.random() < 0.1 else rng.uniform(-5.0, 5.0)


def random_arms(rng: random.Random) -> HumanArms:
    msg = HumanArms(source=rng.randint(0, 255), capsules=[
        ArmCapsule(side=rng.randint(0, 255), kind=rng.randint(0, 255),
                   start=Point(x=number(rng), y=number(rng), z=number(rng)),
                   end=Point(x=number(rng), y=number(rng), z=number(rng)), radius=number(rng))
        for _ in range(rng.randint(0, 7))])
    msg.header.stamp.sec = rng.randint(-2**31, 2**31 - 1)
    msg.header.stamp.nanosec = rng.randint(0, 2**32 - 1)
    msg.header.frame_id = "".join(rng.choice("wörld_/") for _ in range(rng.randint(0, 13)))
    return msg


def random_safety(rng: random.Random) -> SimSafety:
    msg = SimSafety(tick_contacts=rng.randint(0, 2**32 - 1),
                    episode_contacts=rng.randint(0, 2**32 - 1),
                    episode_contact_ticks=rng.randint(0, 2**32 - 1),
                    tick_min_distance=number(rng), episode_min_distance=number(rng))
    msg.header.stamp.sec = rng.randint(-2**31, 2**31 - 1)
    msg.header.stamp.nanosec = rng.randint(0, 2**32 - 1)
    msg.header.frame_id = "".join(rng.choice("world") for _ in range(rng.randint(0, 13)))
    return msg


def same(a, b) -> bool:
    """Equal, NaN equal to NaN (bit patterns aside)."""
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return type(a) is type(b) and a == b


def test_the_readers_are_on():
    assert cdr.human_arms_fields(serialize_message(HumanArms())) is not None
    assert cdr.sim_safety_fields(serialize_message(SimSafety())) is not None


def arms_fields(msg: HumanArms) -> tuple:
    return (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id, msg.source,
            [(c.side, c.kind, (c.start.x, c.start.y, c.start.z, c.end.x, c.end.y, c.end.z,
                               c.radius)) for c in msg.capsules])


def safety_fields(msg: SimSafety) -> tuple:
    return (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id,
            (msg.tick_contacts, msg.episode_contacts, msg.episode_contact_ticks),
            (msg.tick_min_distance, msg.episode_min_distance))


@pytest.mark.parametrize("make, msg_type, read, expected", [
    (random_arms, HumanArms, cdr.human_arms_fields, arms_fields),
    (random_safety, SimSafety, cdr.sim_safety_fields, safety_fields)])
def test_fields_equal_rclpys_message(make, msg_type, read, expected):
    rng = random.Random(0)
    for _ in range(500):
        data = serialize_message(make(rng))
        assert same(read(data), expected(deserialize_message(data, msg_type)))


def test_read_human_arms_of_bytes_equals_of_the_message():
    rng = random.Random(2)
    valid = 0
    for _ in range(300):
        msg = random_arms(rng)
        for capsule in msg.capsules[::2]:  # half the capsules made valid
            capsule.side, capsule.kind, capsule.radius = capsule.side % 2, capsule.kind % 2, 0.05
            for point in (capsule.start, capsule.end):
                point.x, point.y, point.z = 0.1, -0.2, 0.3
        data = serialize_message(msg)
        try:
            expected = human_arms_from_msg(deserialize_message(data, HumanArms))
        except ValueError as exc:
            with pytest.raises(ValueError, match=str(exc).split(":")[0]):
                read_human_arms(data)
            continue
        valid += 1
        frame_id, arms = read_human_arms(data)
        assert frame_id == msg.header.frame_id and arms.stamp == expected.stamp
        for got, want in zip(arms.capsules, expected.capsules, strict=True):
            assert got.side is want.side and got.kind is want.kind
            assert np.array_equal(got.start, want.start) and np.array_equal(got.end, want.end)
            assert got.radius == want.radius and not got.start.flags.writeable
    assert valid > 10


def test_other_bytes_are_left_to_rclpy():
    data = serialize_message(random_arms(random.Random(3)))
    for cut in range(len(data)):
        assert cdr.human_arms_fields(data[:cut]) is None
    big_endian = b"\x00\x00" + data[2:]
    assert cdr.human_arms_fields(big_endian) is None
    safety = serialize_message(random_safety(random.Random(4)))
    for cut in range(len(safety)):
        assert cdr.sim_safety_fields(safety[:cut]) is None


def test_arms_from_fields_equal_capsules_checked_one_by_one():
    """The (K, 7) array check accepts what the Capsule constructor accepts, holds the same
    values and names the same bad capsule."""
    from hrc_domain.ros.conversions import human_arms_from_fields
    from hrc_domain.types import Capsule

    rng = random.Random(5)
    bad_values = (math.nan, math.inf, -math.inf, 0.0, -0.01)
    accepted = rejected = 0
    for _ in range(400):
        rows = []
        for _ in range(rng.randrange(0, 6)):
            numbers = [rng.uniform(-1.0, 1.0) for _ in range(6)] + [rng.uniform(0.01, 0.1)]
            side, kind = rng.randrange(2), rng.randrange(2)
            if rng.random() < 0.1:
                numbers[rng.randrange(7)] = rng.choice(bad_values)
            if rng.random() < 0.03:
                side = rng.choice((2, -1))
            if rng.random() < 0.03:
                kind = 7
            rows.append((side, kind, tuple(numbers)))
        try:
            want = [Capsule(side, kind, np.array(n[:3]), np.array(n[3:6]), n[6])
                    for side, kind, n in rows]
        except ValueError:
            want = None
        if want is None or any(c.radius <= 0 for c in want):
            with pytest.raises(ValueError, match=r"capsule \d"):
                human_arms_from_fields(1, 5, rows)
            rejected += 1
            continue
        arms = human_arms_from_fields(1, 5, rows)
        accepted += 1
        assert arms.stamp == 1.000000005 and len(arms.capsules) == len(want)
        for got, ref in zip(arms.capsules, want, strict=True):
            assert (got.side, got.kind, got.radius) == (ref.side, ref.kind, ref.radius)
            assert got.start.tolist() == ref.start.tolist()
            assert got.end.tolist() == ref.end.tolist()
        starts, ends, radii = arms.arrays()
        assert starts.shape == (len(rows), 3) and not radii.flags.writeable
    assert accepted > 100 and rejected > 50
