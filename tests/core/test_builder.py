"""SkeletonBuilder: a body described joint by joint, and the skeleton's tree printout."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack import Skeleton, SkeletonBuilder, SkeletonError, default_human, forward_kinematics
from artrack.core.humans import MODEL_POINTS
from artrack.core.skeleton import ROTATION, TRANSLATION


def _arm() -> Skeleton:
    b = SkeletonBuilder("arm")
    b.add_joint("shoulder", kind="root")
    b.add_joint("elbow", parent="shoulder", offset=(0, -0.3, 0), kind="ball", limits={"z": (-1.5, 1.5)})
    b.add_joint("wrist", parent="elbow", offset=(0, -0.25, 0), kind="hinge", limits=(-2.6, 0.0), radius=0.03)
    b.add_joint("hand", parent="wrist", offset=(0, -0.08, 0), kind="fixed", end_effector=False)
    return b.build()


def test_arm_arrays_are_exactly_what_was_described():
    arm = _arm()
    assert arm.joint_names == ("shoulder", "elbow", "wrist", "hand")
    np.testing.assert_array_equal(arm.parents, [-1, 0, 1, 2])
    assert arm.joint_types == ("root", "ball", "hinge", "fixed")
    assert arm.dof_names == ("shoulder.Tx", "shoulder.Ty", "shoulder.Tz", "shoulder.Ry", "shoulder.Rx",
                             "shoulder.Rz", "elbow.Rz", "elbow.Rx", "elbow.Ry", "wrist.Rx")
    np.testing.assert_array_equal(arm.dof_kind, [TRANSLATION] * 3 + [ROTATION] * 7)
    np.testing.assert_array_equal(arm.dof_joint, [0] * 6 + [1] * 3 + [2])
    np.testing.assert_array_equal(arm.lower[6:], [-1.5, -np.inf, -np.inf, -2.6])
    np.testing.assert_array_equal(arm.upper[6:], [1.5, np.inf, np.inf, 0.0])
    np.testing.assert_array_equal(arm.bones, [[0, 1], [1, 2], [2, 3]])
    assert arm.radii[1] == 0.03
    np.testing.assert_array_equal(arm.end_effectors, [0, 1, 2])


def test_hinge_about_any_axis_bends_the_hand_on_its_circle():
    b = SkeletonBuilder("finger")
    b.add_joint("base", kind="fixed")
    b.add_joint("knuckle", "base", (0.1, 0, 0), "hinge", axis=(0, 0, 2.0))
    b.add_joint("tip", "knuckle", (0.05, 0, 0), "fixed")
    sk = b.build()
    np.testing.assert_allclose(sk.dof_axis, [[0, 0, 1]])
    pos = forward_kinematics(sk, np.array([[np.pi / 2]]))[0]
    np.testing.assert_allclose(pos[2], [0.1, 0.05, 0.0], atol=1e-12)


def _builder_human() -> Skeleton:
    """The built-in human re-described with the builder (same joints, offsets, axes and limits)."""
    ref = default_human()
    b = SkeletonBuilder("copy")
    for j, (name, parent, kind, axes) in enumerate(MODEL_POINTS):
        sl = ref.dof_slices[j]
        rot = [d for d in range(sl.start, sl.stop) if ref.dof_kind[d] == ROTATION]
        limits = {ref.dof_names[d][-1]: (ref.lower[d], ref.upper[d]) for d in rot}
        b.add_joint(name, parent, ref.offsets[j], kind, axes=axes.lower(), limits=limits)
    return b.build()


def test_builder_reproduces_the_built_in_humans_degrees_of_freedom():
    ref, sk = default_human(), _builder_human()
    assert sk.dof_names == ref.dof_names
    np.testing.assert_array_equal(sk.dof_axis, ref.dof_axis)
    np.testing.assert_array_equal(sk.lower, ref.lower)
    np.testing.assert_array_equal(sk.upper, ref.upper)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_builder_human_moves_like_the_built_in_one(seed):
    ref, sk = default_human(), _builder_human()
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(ref.lower), ref.lower, -np.pi)
    hi = np.where(np.isfinite(ref.upper), ref.upper, np.pi)
    theta = rng.uniform(lo, hi, (4, ref.n_dof))
    np.testing.assert_allclose(forward_kinematics(sk, theta), forward_kinematics(ref, theta), atol=1e-12)


@pytest.mark.parametrize("build, match", [
    (lambda b: b.build(), "add at least one joint"),
    (lambda b: b.add_joint("a").add_joint("a", "a"), "joint 'a': a joint of that name was already added"),
    (lambda b: b.add_joint("a").add_joint("b", "c"), "joint 'b': parent 'c' has not been added yet"),
    (lambda b: b.add_joint("a").add_joint("b"), "joint 'b': only the first joint may have no parent"),
    (lambda b: b.add_joint("a", kind="socket"), "joint 'a': kind must be one of root, ball, hinge, fixed"),
    (lambda b: b.add_joint("a", kind="hinge", axes="xy"), "joint 'a': a hinge joint has 1 rotation axes"),
    (lambda b: b.add_joint("a", kind="ball", axes="xxz"), "joint 'a': axes must be distinct letters"),
    (lambda b: b.add_joint("a", kind="hinge", limits=(1.0, -1.0)), "lower <= upper"),
    (lambda b: b.add_joint("a", kind="hinge", limits={"y": (0, 1)}), r"limits for axes \['y'\]"),
    (lambda b: b.add_joint("a", kind="ball", axis=(1, 0, 0)), "an axis vector is for hinges"),
    (lambda b: b.add_joint("a", kind="hinge", axis=(0, 0, 0)), "axis must be a non-zero 3-vector"),
    (lambda b: b.add_joint("a", offset=(0, np.nan, 0)), "offset must be 3 finite numbers"),
    (lambda b: b.add_joint("a", radius=-1.0), "radius must be a non-negative"),
    (lambda b: b.add_joint("a").add_bone("a", "z"), "names unknown point 'z'"),
])
def test_bad_descriptions_name_the_joint(build, match):
    with pytest.raises(SkeletonError, match=match):
        build(SkeletonBuilder("body"))


def test_tree_printout_is_short_and_exact():
    arm = _arm()
    assert repr(arm) == "Skeleton('arm': 4 points, 10 DoF, 3 bones, 3 end-effectors)"
    assert str(arm).splitlines() == [
        "Skeleton('arm': 4 points, 10 DoF, 3 bones, 3 end-effectors)",
        "shoulder *  root  (+0.000, +0.000, +0.000)  Tx Ty Tz Ry Rx Rz",
        "└─ elbow *  ball  (+0.000, -0.300, +0.000)  Rz[-86,86] Rx Ry",
        "   └─ wrist *  hinge  (+0.000, -0.250, +0.000)  Rx[-149,0]",
        "      └─ hand  fixed  (+0.000, -0.080, +0.000)",
        "(* end-effector; offsets in metres; limits in degrees or metres)",
    ]
    human = default_human()
    assert len(repr(human)) < 100
    assert len(str(human).splitlines()) == human.n_joints + 2


def test_a_wrong_argument_type_is_a_type_error_everywhere():
    """Not a Skeleton (or not a Motion) where one belongs: TypeError, from every public entry point."""
    import artrack
    from artrack.observation.likelihood import HalfCylinderLikelihood
    from artrack.priors import AngularPrior, ProjectedPrior, TangentPrior
    from artrack.simulation.sensor import StereoCamera, simulate_points, simulate_points_from_positions

    bad, sk = [1, 2, 3], default_human()
    th = sk.zero_pose()[None]
    calls = [
        lambda: artrack.forward_kinematics(bad, th), lambda: artrack.jacobian(bad, th),
        lambda: artrack.spatial_covariance(bad, th, np.ones(28)), lambda: artrack.end_effector_positions(bad, th),
        lambda: artrack.project(bad, th, np.zeros((1, 45))), lambda: artrack.fit_angles(bad, np.zeros((3, 16, 3))),
        lambda: artrack.tracking_skeleton(bad), lambda: artrack.ground_truth_positions(bad, sk),
        lambda: AngularPrior(bad, np.ones(28)), lambda: ProjectedPrior(bad, np.ones(45)),
        lambda: TangentPrior(bad, np.ones(45)), lambda: HalfCylinderLikelihood(bad, np.zeros(3)),
        lambda: artrack.Tracker(bad, None, None, 10, np.random.default_rng(), th[0]),
        lambda: simulate_points(bad, th[0], StereoCamera(), np.random.default_rng()),
        lambda: simulate_points_from_positions(bad, np.zeros((16, 3)), StereoCamera(), np.random.default_rng()),
        lambda: artrack.write_bvh("unused.bvh", bad),
    ]
    for i, call in enumerate(calls):
        with pytest.raises(TypeError):
            call()
