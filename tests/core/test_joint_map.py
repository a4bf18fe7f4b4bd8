"""Joint aliases of every exporter family, the user's joint map, and the mapping's errors."""

from __future__ import annotations

import numpy as np
import pytest

from artrack import read_bvh, tracking_skeleton
from artrack.core.joint_map import MAPPED_POINTS, aliases, map_joints, match_joint, normalise
from artrack.errors import SkeletonError

from ..io.bvh_corpus import FAMILIES, expected_mapping, make_bvh, write

# name lists as exporters write them (only the joints that matter, plus look-alikes that must NOT match)
FAMILY_NAMES = {
    "cmu-daz": (["Hips", "LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "LowerBack", "Spine",
                 "Spine1", "Neck", "Neck1", "Head", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand",
                 "LeftFingerBase", "RightShoulder", "RightArm", "RightForeArm", "RightHand", "RHipJoint",
                 "RightUpLeg", "RightLeg", "RightFoot"],
                {"l_shoulder": "LeftArm", "l_hip": "LeftUpLeg", "l_knee": "LeftLeg", "neck": "Neck",
                 "r_wrist": "RightHand"}),
    "cmu-3dsmax": (["Hips", "LeftHip", "LeftKnee", "LeftAnkle", "LeftToe", "RightHip", "RightKnee", "RightAnkle",
                    "Chest", "Chest2", "LeftCollar", "LeftShoulder", "LeftElbow", "LeftWrist", "RightCollar",
                    "RightShoulder", "RightElbow", "RightWrist", "Neck", "Head"],
                   {"l_shoulder": "LeftShoulder", "l_elbow": "LeftElbow", "l_wrist": "LeftWrist",
                    "l_hip": "LeftHip", "l_ankle": "LeftAnkle"}),
    "xsens": (["Pelvis", "L5", "L3", "T12", "T8", "Neck", "Head", "RightShoulder", "RightUpperArm",
               "RightForeArm", "RightHand", "LeftShoulder", "LeftUpperArm", "LeftForeArm", "LeftHand",
               "RightUpperLeg", "RightLowerLeg", "RightFoot", "RightToe", "LeftUpperLeg", "LeftLowerLeg",
               "LeftFoot", "LeftToe"],
              {"pelvis": "Pelvis", "l_shoulder": "LeftUpperArm", "r_knee": "RightLowerLeg"}),
    "reallusion": (["CC_Base_BoneRoot", "CC_Base_Hip", "CC_Base_Pelvis", "CC_Base_L_Thigh", "CC_Base_L_Calf",
                    "CC_Base_L_Foot", "CC_Base_L_CalfTwist01", "CC_Base_Waist", "CC_Base_Spine01",
                    "CC_Base_Spine02", "CC_Base_NeckTwist01", "CC_Base_NeckTwist02", "CC_Base_Head",
                    "CC_Base_L_Clavicle", "CC_Base_L_Upperarm", "CC_Base_L_UpperarmTwist01", "CC_Base_L_Forearm",
                    "CC_Base_L_Hand", "CC_Base_R_Upperarm"],
                   {"pelvis": "CC_Base_Pelvis", "l_knee": "CC_Base_L_Calf", "neck": "CC_Base_NeckTwist01",
                    "l_shoulder": "CC_Base_L_Upperarm", "r_shoulder": "CC_Base_R_Upperarm"}),
    "motive": (["Skeleton_Hip", "Skeleton_Ab", "Skeleton_Chest", "Skeleton_Neck", "Skeleton_Head",
                "Skeleton_LShoulder", "Skeleton_LUArm", "Skeleton_LFArm", "Skeleton_LHand", "Skeleton_LThigh",
                "Skeleton_LShin", "Skeleton_LFoot"],
               {"pelvis": "Skeleton_Hip", "l_shoulder": "Skeleton_LUArm", "l_elbow": "Skeleton_LFArm"}),
    "kinect": (["SpineBase", "SpineMid", "SpineShoulder", "Neck", "Head", "ShoulderLeft", "ElbowLeft", "WristLeft",
                "HandLeft", "HipLeft", "KneeLeft", "AnkleLeft", "FootLeft"],
               {"pelvis": "SpineBase", "l_shoulder": "ShoulderLeft", "l_wrist": "WristLeft", "l_ankle": "AnkleLeft",
                "neck": "Neck"}),
    "blender": (["pelvis", "spine", "neck", "head", "shoulder.L", "upper_arm.L", "forearm.L", "hand.L", "thigh.L",
                 "shin.L", "foot.L"],
                {"l_shoulder": "upper_arm.L", "l_elbow": "forearm.L", "l_knee": "shin.L"}),
    "mixamo-variants": (["mixamorig1:Hips", "mixamorig1:LeftArm", "mixamorig_LeftForeArm", "mixamorig:Neck"],
                        {"pelvis": "mixamorig1:Hips", "l_shoulder": "mixamorig1:LeftArm",
                         "l_elbow": "mixamorig_LeftForeArm", "neck": "mixamorig:Neck"}),
    "bandai": (["joint_Root", "Hips", "Spine", "Chest", "Neck", "Head", "Shoulder_L", "UpperArm_L", "LowerArm_L",
                "Hand_L", "UpperLeg_L", "LowerLeg_L", "Foot_L", "Toes_L"],
               {"pelvis": "Hips", "l_shoulder": "UpperArm_L", "l_elbow": "LowerArm_L", "l_ankle": "Foot_L"}),
}


@pytest.mark.parametrize("family", list(FAMILY_NAMES))
def test_family_names(family):
    names, expected = FAMILY_NAMES[family]
    got = map_joints(names).joints
    for point, joint in expected.items():
        assert got[point] == joint, point
    # no joint stands for two points
    used = [j for j in got.values() if j is not None]
    assert len(used) == len(set(used))


@pytest.mark.parametrize("family", list(FAMILIES))
def test_corpus_families_map_completely(tmp_path, family):
    m = read_bvh(write(tmp_path, make_bvh(family, frames=1)))
    mapping = map_joints(m.joint_names, parents=m.skeleton.parents)
    assert mapping.complete, mapping.missing
    for point, joint in expected_mapping(family).items():
        if joint is None:
            assert mapping.how[point] == "synthesised"
        else:
            assert mapping.joints[point] == joint and mapping.how[point] == "alias"


def test_user_joint_map_wins_and_is_checked(tmp_path):
    m = read_bvh(write(tmp_path, make_bvh("mixamo", frames=2)))
    # swap the arms on purpose: the user's word wins over the aliases
    swapped = {"l_shoulder": "mixamorig:RightArm", "l_elbow": "mixamorig:RightForeArm",
               "l_wrist": "mixamorig:RightHand", "r_shoulder": "mixamorig:LeftArm",
               "r_elbow": "mixamorig:LeftForeArm", "r_wrist": "mixamorig:LeftHand"}
    model = tracking_skeleton(m, joint_map=swapped)
    gt = dict(zip(model.joint_names, model.ground_truth))
    assert gt["l_shoulder"] == "mixamorig:RightArm" and gt["r_wrist"] == "mixamorig:LeftHand"
    # a case-insensitive match of a joint name is accepted
    model = tracking_skeleton(m, joint_map={"neck": "MIXAMORIG:NECK"})
    assert dict(zip(model.joint_names, model.ground_truth))["neck"] == "mixamorig:Neck"
    with pytest.raises(SkeletonError, match="'elbow' is not a point of the tracking model"):
        tracking_skeleton(m, joint_map={"elbow": "mixamorig:LeftForeArm"})
    with pytest.raises(SkeletonError, match="the file has no joint 'Nope'"):
        tracking_skeleton(m, joint_map={"l_elbow": "Nope"})
    # the map can travel with the motion (read_bvh(joint_map=...), --joint-map)
    m2 = read_bvh(m.source, joint_map=swapped)
    assert dict(zip(*[tracking_skeleton(m2).joint_names, tracking_skeleton(m2).ground_truth]))["l_elbow"] == \
        "mixamorig:RightForeArm"


def test_failure_lists_model_points_file_joints_and_the_unmatched(tmp_path):
    text = make_bvh("mixamo", frames=1).replace("mixamorig:LeftForeArm", "Lfa").replace("mixamorig:Head", "Top")
    m = read_bvh(write(tmp_path, text))
    with pytest.raises(SkeletonError) as info:
        tracking_skeleton(m)
    msg = str(info.value)
    assert "no joint matched the model's points ['head', 'l_elbow']" in msg
    assert "Model points: ['pelvis', 'neck', 'head'" in msg
    assert "'Lfa'" in msg and "'Top'" in msg and "joint_map=" in msg and "--joint-map" in msg


def test_match_joint_and_aliases_stay_compatible():
    assert match_joint(["Hips", "LeftArm"], "spine") == "Hips"
    assert match_joint(["UpperArm_L"], "l_shoulder") == "UpperArm_L"
    assert aliases("l_knee")[:2] == ["llowerleg", "leftlowerleg"]
    with pytest.raises(SkeletonError, match="unknown model point"):
        aliases("tail")
    assert normalise("mixamorig:LeftArm") == ["leftarm"]
    assert "lthigh" in normalise("CC_Base_L_Thigh")
    assert "shoulderleft" in normalise("mShoulderLeft")
    assert len(MAPPED_POINTS) == 15


def test_neck_synthesis_needs_the_tree():
    names = ["Hips", "Spine", "Head"]
    assert map_joints(names).how["neck"] == "missing"
    m = map_joints(names, parents=np.array([-1, 0, 1]))
    assert m.how["neck"] == "synthesised" and m.synthesised["neck"] == ("Spine", "Head")
