"""Forward kinematics and the analytic Jacobian."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack import forward_kinematics, jacobian, spatial_covariance
from artrack.core.humans import default_human, tracking_skeleton
from artrack.core.kinematics import (
    axis_angle_matrix,
    end_effector_jacobian,
    end_effector_spread,
    forward_kinematics_and_jacobian,
)
from artrack.core.skeleton import ROTATION

from ..conftest import random_poses

HUMAN = default_human()


def central_differences(skeleton, theta, h=1e-6):
    D = skeleton.n_dof
    cols = []
    for n in range(D):
        e = np.zeros(D)
        e[n] = h
        plus = forward_kinematics(skeleton, theta + e, backend="numpy")
        minus = forward_kinematics(skeleton, theta - e, backend="numpy")
        cols.append(((plus - minus) / (2 * h)).reshape(-1))
    return np.stack(cols, axis=1)


def check_jacobian(skeleton, theta):
    analytic = jacobian(skeleton, theta)
    numeric = central_differences(skeleton, theta)
    scale = max(1.0, np.abs(numeric).max())
    np.testing.assert_allclose(analytic, numeric, rtol=1e-6, atol=1e-6 * scale)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_jacobian_matches_finite_differences_default_human(seed):
    check_jacobian(HUMAN, random_poses(HUMAN, 1, seed)[0])


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_jacobian_matches_finite_differences_tracking_skeleton(wave_model, seed):
    check_jacobian(wave_model, random_poses(wave_model, 1, seed)[0])


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_jacobian_matches_finite_differences_full_bvh_skeleton(wave_motion, seed):
    sk = wave_motion.skeleton
    rng = np.random.default_rng(seed)
    theta = wave_motion.theta[rng.integers(wave_motion.n_frames)].copy()
    rot = sk.dof_kind == ROTATION
    theta[rot] += rng.uniform(-np.pi, np.pi, rot.sum())
    check_jacobian(sk, theta)


def test_jacobian_cmu_skeleton(data_dir):
    from artrack import read_bvh
    m = read_bvh(data_dir / "cmu" / "131_01.bvh")
    check_jacobian(m.skeleton, m.theta[100])
    check_jacobian(tracking_skeleton(m), random_poses(tracking_skeleton(m), 1, 3)[0])


@pytest.mark.parametrize("skeleton_name", ["human", "wave"])
def test_numba_equals_numpy(skeleton_name, request):
    sk = HUMAN if skeleton_name == "human" else request.getfixturevalue("wave_motion").skeleton
    theta = random_poses(sk, 64, seed=1)
    p1, R1 = forward_kinematics(sk, theta, rotations=True)
    p2, R2 = forward_kinematics(sk, theta, rotations=True, backend="numpy")
    np.testing.assert_allclose(p1, p2, atol=1e-12)
    np.testing.assert_allclose(R1, R2, atol=1e-12)
    np.testing.assert_allclose(jacobian(sk, theta), jacobian(sk, theta, backend="numpy"), atol=1e-12)


def test_single_pose_and_batch_agree():
    theta = random_poses(HUMAN, 3, seed=2)
    batch = forward_kinematics(HUMAN, theta)
    assert batch.shape == (3, HUMAN.n_joints, 3)
    np.testing.assert_array_equal(forward_kinematics(HUMAN, theta[1]), batch[1])
    assert jacobian(HUMAN, theta[1]).shape == (3 * HUMAN.n_joints, HUMAN.n_dof)


def test_out_buffers_are_filled_and_checked():
    theta = random_poses(HUMAN, 5, seed=3)
    pos = np.empty((5, HUMAN.n_joints, 3))
    jac = np.empty((5, 3 * HUMAN.n_joints, HUMAN.n_dof))
    p, j = forward_kinematics_and_jacobian(HUMAN, theta, out_positions=pos, out_jacobian=jac)
    assert p is pos and j is jac
    np.testing.assert_allclose(pos, forward_kinematics(HUMAN, theta, backend="numpy"), atol=1e-12)
    with pytest.raises(ValueError, match="out_jacobian"):
        forward_kinematics_and_jacobian(HUMAN, theta, out_jacobian=np.empty((4, 3, 2)))


def test_bad_theta_rejected():
    with pytest.raises(ValueError, match=r"shape \(N, 28\)"):
        forward_kinematics(HUMAN, np.zeros(27))
    with pytest.raises(ValueError, match="non-finite"):
        forward_kinematics(HUMAN, np.full(28, np.nan))
    with pytest.raises(ValueError, match="backend"):
        forward_kinematics(HUMAN, np.zeros(28), backend="cuda")


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_bone_lengths_preserved(seed):
    theta = random_poses(HUMAN, 4, seed)
    pos = forward_kinematics(HUMAN, theta)
    rest = forward_kinematics(HUMAN, HUMAN.zero_pose())
    for a, b in HUMAN.bones:
        np.testing.assert_allclose(np.linalg.norm(pos[:, b] - pos[:, a], axis=-1),
                                   np.linalg.norm(rest[b] - rest[a]), atol=1e-12)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), angle=st.floats(-2.5, 0.0))
def test_hinge_moves_only_descendants_on_a_circle(seed, angle):
    sk = HUMAN
    n = sk.dof_index("l_elbow.Rx")
    theta = random_poses(sk, 1, seed)[0]
    moved = theta.copy()
    moved[n] = angle
    (p0, R0), (p1, _) = forward_kinematics(sk, theta, rotations=True), forward_kinematics(sk, moved, rotations=True)
    elbow, wrist = sk.index("l_elbow"), sk.index("l_wrist")
    still = [j for j in range(sk.n_joints) if j != wrist]
    np.testing.assert_allclose(p1[still], p0[still], atol=1e-12)
    # the wrist stays on the circle about the hinge axis through the elbow
    axis = R0[elbow] @ np.array([1.0, 0.0, 0.0])
    d0, d1 = p0[wrist] - p0[elbow], p1[wrist] - p1[elbow]
    assert np.dot(d0, axis) == pytest.approx(np.dot(d1, axis), abs=1e-12)
    assert np.linalg.norm(d0) == pytest.approx(np.linalg.norm(d1), abs=1e-12)
    # and turned by exactly the angle change about that axis
    expected = axis_angle_matrix(axis, np.array([angle - theta[n]]))[0] @ d0
    np.testing.assert_allclose(d1, expected, atol=1e-12)


def test_spatial_covariance_is_j_sigma_jt_and_grows_along_chains():
    theta = HUMAN.zero_pose()
    # the limbs' own angles only: torso turns move a hanging hand less than the
    # elbow because the hand hangs closer to the pelvis
    limb = [n for n, name in enumerate(HUMAN.dof_names) if name.split(".")[0][2:] in
            ("shoulder", "elbow", "hip", "knee")]
    variances = np.zeros(HUMAN.n_dof)
    variances[limb] = np.deg2rad(2.0) ** 2
    cov = spatial_covariance(HUMAN, theta, variances)
    _, J = end_effector_jacobian(HUMAN, theta)
    np.testing.assert_allclose(cov, J @ np.diag(variances) @ J.T, atol=1e-15)
    std = dict(zip(HUMAN.end_effector_names, end_effector_spread(cov)))
    assert std["pelvis"] == 0.0
    assert std["l_wrist"] > std["l_elbow"] > std["l_shoulder"] == 0
    assert std["l_ankle"] > std["l_knee"] > 0
    # a joint's contribution has norm |Δ| (paper Sec. 2): one DoF, one end-effector
    only = np.zeros(HUMAN.n_dof)
    only[HUMAN.dof_index("l_elbow.Rx")] = 1.0
    c = spatial_covariance(HUMAN, theta, only)
    i = HUMAN.end_effector_names.index("l_wrist")
    assert np.sqrt(np.trace(c[3 * i:3 * i + 3, 3 * i:3 * i + 3])) == pytest.approx(0.26)


def test_spatial_covariance_argument_checks():
    with pytest.raises(ValueError, match="sigma_theta"):
        spatial_covariance(HUMAN, HUMAN.zero_pose(), np.ones(3))
    with pytest.raises(ValueError, match="non-negative"):
        spatial_covariance(HUMAN, HUMAN.zero_pose(), -np.ones(HUMAN.n_dof))
