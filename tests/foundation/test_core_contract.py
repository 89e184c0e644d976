"""The shared core types agree with hrc_interfaces constants and validate their input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hrc_domain.panda import Q_HOME, Q_MAX, Q_MIN, within_limits
from hrc_domain.scene import default_cell
from hrc_domain.types import BlockState, Capsule, CapsuleKind, HumanArmsState, Side


def test_enums_equal_message_constants():
    from hrc_interfaces.msg import ArmCapsule, TaskObject

    assert (Side.LEFT, Side.RIGHT) == (ArmCapsule.SIDE_LEFT, ArmCapsule.SIDE_RIGHT)
    assert (CapsuleKind.CYLINDER, CapsuleKind.SPHERE) == (ArmCapsule.KIND_CYLINDER,
                                                          ArmCapsule.KIND_SPHERE)
    assert (BlockState.ON_TABLE, BlockState.HELD, BlockState.IN_BIN) == (
        TaskObject.STATE_ON_TABLE, TaskObject.STATE_HELD, TaskObject.STATE_IN_BIN)


@pytest.mark.parametrize("start, radius", [((np.nan, 0, 0), 0.05), ((0, 0, 0), 0.0),
                                           ((0, np.inf, 0), 0.05), ((0, 0, 0), np.nan)])
def test_capsule_rejects_bad_geometry(start, radius):
    with pytest.raises(ValueError):
        Capsule(Side.LEFT, CapsuleKind.SPHERE, start, (0, 0, 0), radius)


def test_hand_xy_finds_the_sphere_of_a_side():
    arms = HumanArmsState(1.0, (
        Capsule(Side.LEFT, CapsuleKind.CYLINDER, (0.7, 0.1, 0.1), (0.5, 0.1, 0.1), 0.045),
        Capsule(Side.LEFT, CapsuleKind.SPHERE, (0.42, 0.1, 0.1), (0.42, 0.1, 0.1), 0.06)))
    np.testing.assert_allclose(arms.hand_xy(Side.LEFT), [0.42, 0.1])
    assert arms.hand_xy(Side.RIGHT) is None


def test_home_pose_inside_official_limits():
    assert within_limits(Q_HOME)
    assert not within_limits(Q_MAX + 0.01)
    assert not within_limits(np.r_[Q_MIN[:6], np.nan])
    assert not within_limits(Q_HOME[:6])


def test_scene_workspace():
    scene = default_cell()
    assert scene.in_workspace((0.5, 0.0))
    assert not scene.in_workspace((0.1, 0.0))
    assert not scene.in_workspace((np.nan, 0.0))
    with pytest.raises(ValueError):
        dataclasses.replace(default_cell(), workspace_low=(0.7, 0.0), workspace_high=(0.3, 0.1))
