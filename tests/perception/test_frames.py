"""Transform parameters: both formats, round trips, and rejection of malformed values."""

import numpy as np
import pytest
from hrc_perception.core.frames import (
    invert_transform,
    matrix_to_quaternion,
    parse_transform,
    quaternion_to_matrix,
    transform_points,
)


def random_quaternion(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


@pytest.mark.parametrize("seed", range(5))
def test_quaternion_round_trip(seed):
    rng = np.random.default_rng(seed)
    q = random_quaternion(rng)
    q = q if q[3] >= 0 else -q
    rotation = quaternion_to_matrix(q)
    assert np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    assert np.allclose(matrix_to_quaternion(rotation), q, atol=1e-9)


def test_seven_and_sixteen_value_forms_agree():
    # 90 degrees about z, then translated.
    pose = [0.1, 0.2, 0.3, 0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]
    transform = parse_transform(pose)
    assert np.allclose(transform_points(transform, [1.0, 0.0, 0.0]), [0.1, 1.2, 0.3])
    assert np.allclose(parse_transform(transform.ravel().tolist()), transform)


def test_inverse():
    transform = parse_transform([0.5, -0.2, 1.0, 0.2, -0.3, 0.1, np.sqrt(1 - 0.14)])
    points = np.random.default_rng(0).normal(size=(5, 3))
    back = transform_points(invert_transform(transform), transform_points(transform, points))
    assert np.allclose(back, points)


@pytest.mark.parametrize("values, fragment", [
    ([0, 0, 0], "expected 7 values"),
    ([0, 0, 0, 0, 0, 0, 2.0], "unit norm"),
    ([0, 0, float("nan"), 0, 0, 0, 1], "finite"),
    (np.diag([1.0, 1.0, -1.0, 1.0]).ravel().tolist(), "proper rotation"),
    (np.diag([2.0, 1.0, 1.0, 1.0]).ravel().tolist(), "proper rotation"),
    ([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 1, 1], "last row"),
])
def test_malformed_transforms_are_rejected(values, fragment):
    with pytest.raises(ValueError, match=fragment):
        parse_transform(values, "camera.extrinsic")
