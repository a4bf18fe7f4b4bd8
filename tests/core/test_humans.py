"""The tracking skeleton, the default human and motion."""

from __future__ import annotations

import numpy as np
import pytest

from artrack import default_human, default_motion, forward_kinematics, ground_truth_positions, read_bvh, tracking_skeleton
from artrack.core.humans import MODEL_POINTS, find_joint

from ..conftest import ALL_CLIPS, needs_data

EXPECTED_GT = {
    "bandai": {"pelvis": "Hips", "neck": "Neck", "head": "Head", "l_shoulder": "UpperArm_L",
               "l_elbow": "LowerArm_L", "l_wrist": "Hand_L", "r_knee": "LowerLeg_R", "r_ankle": "Foot_R"},
    "cmu": {"pelvis": "Hips", "neck": "Neck", "head": "Head", "l_shoulder": "LeftShoulder",
            "l_elbow": "LeftElbow", "l_wrist": "LeftWrist", "r_knee": "RightKnee", "r_ankle": "RightAnkle"},
}


def test_default_human_structure():
    sk = default_human()
    assert sk.n_joints == 16 and sk.n_dof == 28 and sk.n_end_effectors == 15 and sk.n_bones == 14
    assert "spine" not in sk.end_effector_names
    types = dict(zip(sk.joint_names, sk.joint_types))
    assert types["l_elbow"] == types["r_knee"] == "hinge"
    assert types["l_shoulder"] == types["l_hip"] == types["neck"] == "ball"
    assert types["pelvis"] == "root"
    # the root's translation is unbounded, every rotation but the yaw is bounded
    assert np.all(np.isinf(sk.lower[:3])) and np.all(np.isinf(sk.upper[:3]))
    bounded = [n for n in sk.dof_names if n != "pelvis.Ry" and ".R" in n]
    assert all(np.isfinite(sk.lower[sk.dof_index(n)]) for n in bounded)
    # left and right mirror each other at rest
    rest = forward_kinematics(sk, sk.zero_pose())
    l, r = rest[sk.index("l_wrist")], rest[sk.index("r_wrist")]
    np.testing.assert_allclose(l * [-1, 1, 1], r)
    assert l[0] > 0  # the person's left is +X
    assert 1.5 < rest[:, 1].max() - rest[:, 1].min() + 0.2 < 1.9  # about 1.75 m tall
    assert np.all(sk.radii > 0.02) and np.all(sk.radii < 0.2)


def test_joint_dofs_are_the_named_points_dofs_in_dof_order():
    m = default_human()
    got = m.joint_dofs(("r_elbow", "l_shoulder", "no_such_point"))
    assert [m.dof_names[d] for d in got] == ["l_shoulder.Rz", "l_shoulder.Rx", "l_shoulder.Ry", "r_elbow.Rx"]
    assert got.dtype == np.int64 and m.joint_dofs(()).shape == (0,)


def test_elbow_and_knee_bend_the_anatomical_way():
    sk = default_human()
    theta = sk.zero_pose()
    theta[sk.dof_index("l_elbow.Rx")] = sk.lower[sk.dof_index("l_elbow.Rx")] / 2  # flex
    theta[sk.dof_index("l_knee.Rx")] = sk.upper[sk.dof_index("l_knee.Rx")] / 2
    p = forward_kinematics(sk, theta)
    assert p[sk.index("l_wrist"), 2] > p[sk.index("l_elbow"), 2] + 0.1   # forearm forward (+Z)
    assert p[sk.index("l_ankle"), 2] < p[sk.index("l_knee"), 2] - 0.1    # shank backward


def test_default_motion_is_inside_the_limits_and_moves_the_arms():
    m = default_motion()
    assert m.n_frames == 150 and m.frame_time == pytest.approx(1 / 30)
    assert np.all(m.skeleton.within_limits(m.theta))
    p = m.positions()
    wrist_travel = np.ptp(p[:, m.skeleton.index("l_wrist")], axis=0).max()
    ankle_travel = np.ptp(p[:, m.skeleton.index("l_ankle")], axis=0).max()
    assert wrist_travel > 0.5 and ankle_travel < 0.1
    gt = ground_truth_positions(m, m.skeleton)
    np.testing.assert_array_equal(gt, p)
    with pytest.raises(ValueError, match="n_frames"):
        default_motion(1)


@needs_data
@pytest.mark.parametrize("path", ALL_CLIPS, ids=lambda p: p.name)
def test_tracking_skeleton_of_every_clip(path):
    m = read_bvh(path)
    model = tracking_skeleton(m)
    assert model.n_dof == 28 and model.n_joints == 16
    expected = EXPECTED_GT["cmu" if "cmu" in str(path) else "bandai"]
    names = dict(zip(model.joint_names, model.ground_truth))
    for point, joint in expected.items():
        assert names[point] == joint
    gt = ground_truth_positions(m, model)
    assert gt.shape == (m.n_frames, 16, 3)
    # the model's segment lengths are the recording's, averaged over left and right
    rest = forward_kinematics(model, model.zero_pose())

    def seg(a, b):
        return np.median(np.linalg.norm(gt[:, model.index(a)] - gt[:, model.index(b)], axis=-1))

    for a, b in (("shoulder", "elbow"), ("knee", "ankle")):
        recorded = 0.5 * (seg("l_" + a, "l_" + b) + seg("r_" + a, "r_" + b))
        model_len = np.linalg.norm(rest[model.index("l_" + a)] - rest[model.index("l_" + b)])
        assert model_len == pytest.approx(recorded, abs=1e-9)


def test_find_joint_reports_what_it_tried():
    sk = default_human()
    with pytest.raises(ValueError, match="cannot find a joint for the model's 'l_wrist'"):
        find_joint(sk.replace(joint_names=[f"j{i}" for i in range(16)]), "l_wrist")


def test_mixamo_style_names_are_recognised():
    names = ["mixamorig:Hips", "mixamorig:Spine", "mixamorig:Neck", "mixamorig:Head", "mixamorig:LeftShoulder",
             "mixamorig:LeftArm", "mixamorig:LeftForeArm", "mixamorig:LeftHand", "mixamorig:LeftUpLeg",
             "mixamorig:LeftLeg", "mixamorig:LeftFoot", "mixamorig:RightArm"]
    sk = default_human()
    fake = sk.replace(joint_names=names + [f"x{i}" for i in range(16 - len(names))])
    assert find_joint(fake, "l_shoulder") == "mixamorig:LeftArm"
    assert find_joint(fake, "l_elbow") == "mixamorig:LeftForeArm"
    assert find_joint(fake, "l_hip") == "mixamorig:LeftUpLeg"
    assert find_joint(fake, "l_knee") == "mixamorig:LeftLeg"
    assert find_joint(fake, "r_shoulder") == "mixamorig:RightArm"
    assert len(MODEL_POINTS) == 16


def test_ground_truth_needs_a_map():
    sk = default_human()
    with pytest.raises(ValueError, match="no ground-truth map"):
        ground_truth_positions(default_motion(), sk)
