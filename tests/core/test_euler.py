"""A joint's angles as a matrix and back, and keeping chosen bones' world rotations (core/euler.py)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack.core.builder import SkeletonBuilder
from artrack.core.euler import joint_angles, joint_axes, joint_rotation, keep_world_rotations
from artrack.core.humans import default_human
from artrack.core.kinematics import forward_kinematics
from artrack.errors import ArgumentError

HUMAN = default_human()
LIMB_ROOTS = ("l_shoulder", "r_shoulder", "l_hip", "r_hip")


def _pose(n=1, seed=0):
    """``n`` poses scattered within the joint limits (radians; the root 1 m up)."""
    rng = np.random.default_rng(seed)
    theta = np.zeros((n, HUMAN.n_dof))
    theta[:, 3:] = rng.normal(0, 0.4, (n, HUMAN.n_dof - 3))
    theta[:, HUMAN.dof_index("pelvis.Ty")] = 1.0
    return HUMAN.clip(theta)


def test_joint_axes_are_the_dofs_in_order():
    idx, seq, signs = joint_axes(HUMAN, HUMAN.index("pelvis"))
    assert [HUMAN.dof_names[i] for i in idx] == ["pelvis.Ry", "pelvis.Rx", "pelvis.Rz"]
    assert seq == "YXZ" and signs.tolist() == [1.0, 1.0, 1.0]
    idx, seq, _ = joint_axes(HUMAN, HUMAN.index("l_elbow"))
    assert [HUMAN.dof_names[i] for i in idx] == ["l_elbow.Rx"] and seq == "X"


def test_joint_rotation_is_the_kinematics_local_rotation():
    theta = _pose(5)
    _, R = forward_kinematics(HUMAN, theta, rotations=True)
    for name in ("l_shoulder", "r_hip", "spine", "l_knee"):
        j = HUMAN.index(name)
        parent = R[:, HUMAN.parents[j]]
        np.testing.assert_allclose(parent @ joint_rotation(HUMAN, theta, j), R[:, j], atol=1e-12)
    np.testing.assert_allclose(joint_rotation(HUMAN, theta, HUMAN.index("pelvis")), R[:, 0], atol=1e-12)


def test_a_negative_axis_is_turned_the_other_way():
    b = SkeletonBuilder("neg")
    b.add_joint("root", None, (0, 0, 0), "hinge", axis=(-1.0, 0.0, 0.0))
    b.add_joint("tip", "root", (0, 1, 0), "fixed")
    b.add_bone("root", "tip")
    model = b.build()
    idx, seq, signs = joint_axes(model, 0)
    assert seq == "X" and signs.tolist() == [-1.0]
    theta = np.array([[0.4]])
    _, R = forward_kinematics(model, theta, rotations=True)
    np.testing.assert_allclose(joint_rotation(model, theta, 0), R[:, 0], atol=1e-12)
    c, s = np.cos(-0.4), np.sin(-0.4)
    np.testing.assert_allclose(R[0, 0], [[1, 0, 0], [0, c, -s], [0, s, c]], atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1.4, 1.4), min_size=3, max_size=3), st.integers(-2, 2))
def test_angles_round_trip_nearest_whole_turns(angles, turns):
    theta = np.zeros((1, HUMAN.n_dof))
    idx = joint_axes(HUMAN, HUMAN.index("pelvis"))[0]
    theta[0, idx] = angles
    R = joint_rotation(HUMAN, theta, 0)
    near = theta[:, idx] + 2 * np.pi * turns
    back = joint_angles(HUMAN, 0, R, near)
    np.testing.assert_allclose(back, near, atol=1e-9)  # the same rotation, the turn nearest ``near``


def test_a_hinge_cannot_take_any_rotation():
    with pytest.raises(ArgumentError, match="l_knee.*only a ball joint"):
        joint_angles(HUMAN, HUMAN.index("l_knee"), np.eye(3)[None], np.zeros((1, 1)))


@settings(max_examples=25, deadline=None)
@given(st.floats(-1.0, 1.0), st.floats(-0.4, 0.4), st.integers(0, 4))
def test_keeping_world_rotations_after_the_pelvis_turns(turn, tilt, seed):
    before = _pose(3, seed)
    after = before.copy()
    after[:, HUMAN.dof_index("pelvis.Ry")] += turn
    after[:, HUMAN.dof_index("pelvis.Rx")] += tilt
    kept = keep_world_rotations(HUMAN, before, after, LIMB_ROOTS)
    _, R0 = forward_kinematics(HUMAN, before, rotations=True)
    _, R1 = forward_kinematics(HUMAN, kept, rotations=True)
    for name in LIMB_ROOTS + ("l_elbow", "r_knee", "l_wrist"):  # the limbs and everything below them
        j = HUMAN.index(name)
        np.testing.assert_allclose(R1[:, j], R0[:, j], atol=1e-9)
    # only the kept joints' angles (and the change itself) differ
    kept_dofs = HUMAN.joint_dofs(LIMB_ROOTS)
    other = np.setdiff1d(np.arange(HUMAN.n_dof), kept_dofs)
    np.testing.assert_array_equal(kept[:, other], after[:, other])
    # the spine is not kept: it turns with the pelvis
    j = HUMAN.index("spine")
    if abs(turn) > 0.05:
        assert np.abs(R1[:, j] - R0[:, j]).max() > 1e-3


def test_a_single_pose_and_the_bad_calls():
    before = _pose(1)[0]
    after = before.copy()
    after[HUMAN.dof_index("pelvis.Ry")] += 0.5
    kept = keep_world_rotations(HUMAN, before, after, ("l_hip",))
    assert kept.shape == (HUMAN.n_dof,)
    with pytest.raises(ArgumentError, match="'spine' is an ancestor of 'l_shoulder'"):
        keep_world_rotations(HUMAN, before, after, ("spine", "l_shoulder"))
    with pytest.raises(ArgumentError, match="same poses"):
        keep_world_rotations(HUMAN, np.stack([before, before]), after, ("l_hip",))
    with pytest.raises(ArgumentError, match="only a ball joint"):
        keep_world_rotations(HUMAN, before, after, ("l_knee",))
