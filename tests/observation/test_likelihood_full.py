"""The full-cylinder skin (fused multi-camera clouds) and the ground-truth-free fit measure."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from artrack.core.humans import default_human
from artrack.core.kinematics import forward_kinematics
from artrack.errors import ArgumentError
from artrack.observation.likelihood import HalfCylinderLikelihood, log_likelihood_segments, skin_distance_squared, skin_fit

A = np.zeros((1, 1, 3))
E = np.array([[[1.0, 0.0, 0.0]]])
R = np.array([0.1])
CAM = np.array([0.0, 0.0, 10.0])


def d(point, skin):
    return float(np.sqrt(skin_distance_squared(A, E, R, np.array([point]), CAM, skin)[0, 0]))


@pytest.mark.parametrize("point, expected", [
    ((0.5, 0.0, 0.3), 0.2),                    # in front: as the half skin
    ((0.5, 0.0, -0.3), 0.2),                   # behind: the far wall is skin too (half skin: to a silhouette)
    ((0.5, 0.0, -0.05), 0.05),                 # inside, far half: to the far wall
    ((0.5, -0.25, 0.0), 0.15),                 # beside
    ((1.3, 0.0, -0.05), 0.3),                  # beyond the end within the radius: to the end disk
    ((1.3, 0.0, -0.4), np.hypot(0.3, 0.3)),    # beyond the end, outside: to the rim
    ((0.5, 0.0, 0.0), 0.1),                    # on the axis
])
def test_full_skin_hand_computed(point, expected):
    assert d(point, "full") == pytest.approx(expected, abs=1e-12)


def test_full_skin_equals_half_skin_on_the_camera_side_and_ignores_the_camera():
    pts = np.array([[0.5, 0.0, 0.3], [0.2, 0.05, 0.12], [1.2, 0.0, 0.5]])
    half = skin_distance_squared(A, E, R, pts, CAM, "half")
    full = skin_distance_squared(A, E, R, pts, CAM, "full")
    np.testing.assert_allclose(full, half)
    other = skin_distance_squared(A, E, R, pts, -CAM, "full")
    np.testing.assert_allclose(other, full)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2 ** 31), tau=st.floats(0.01, 0.5), n=st.integers(1, 6), b=st.integers(1, 5),
       k=st.integers(1, 60))
def test_full_kernel_equals_reference_random(seed, tau, n, b, k):
    rng = np.random.default_rng(seed)
    a = rng.uniform(-1, 1, (n, b, 3))
    e = a + rng.normal(0, 0.4, (n, b, 3))
    radii = rng.uniform(0.0, 0.2, b)
    pts = rng.uniform(-1.5, 1.5, (k, 3))
    ref = log_likelihood_segments(a, e, radii, pts, None, 0.05, tau, backend="numpy", skin="full")
    fast = log_likelihood_segments(a, e, radii, pts, None, 0.05, tau, backend="numba", skin="full")
    np.testing.assert_allclose(fast, ref, rtol=1e-5, atol=1e-9)
    # the full skin contains the half skin, so every point is at least as near to it
    half = log_likelihood_segments(a, e, radii, pts, rng.uniform(-4, 4, 3), 0.05, tau, backend="numpy")
    assert np.all(ref >= half - 1e-9)


def test_full_kernel_many_particles_and_the_class():
    sk = default_human()
    rng = np.random.default_rng(1)
    theta = np.repeat(sk.zero_pose()[None], 64, axis=0)
    theta[:, sk.dof_index("pelvis.Ty")] = 0.95
    theta += rng.normal(0, 0.05, theta.shape)
    pos = forward_kinematics(sk, sk.clip(theta))
    pts = pos[0, rng.integers(0, sk.n_joints, 300)] + rng.normal(0, 0.08, (300, 3))
    fast = HalfCylinderLikelihood(sk, None, skin="full").log_likelihood(sk.clip(theta), pts)
    ref = HalfCylinderLikelihood(sk, None, skin="full", backend="numpy").log_likelihood(sk.clip(theta), pts)
    np.testing.assert_allclose(fast, ref, rtol=1e-7)


def test_skin_argument_is_checked():
    with pytest.raises(ArgumentError, match="skin"):
        log_likelihood_segments(A, E, R, np.zeros((1, 3)), CAM, skin="quarter")
    with pytest.raises(ArgumentError, match="camera centre"):
        HalfCylinderLikelihood(default_human(), None)


def test_fit_measure_sees_a_lost_track():
    sk = default_human()
    th = sk.zero_pose()
    th[sk.dof_index("pelvis.Ty")] = 0.95
    pos = forward_kinematics(sk, th[None])
    # points on the skin: on the front of every bone (radius along +Z, towards a camera at +Z)
    b = sk.bones
    t = np.linspace(0.1, 0.9, 20)
    on = np.concatenate([pos[0, i] + t[:, None] * (pos[0, j] - pos[0, i]) + [0, 0, r]
                         for (i, j), r in zip(b, sk.radii)])
    far = on + [3.0, 0.0, 0.0]
    share, dist = skin_fit(sk, np.concatenate([pos, pos, pos]), [on, far, np.zeros((0, 3))], [0, 1, 5])
    assert share[0] > 0.9 and dist[0] < 0.02
    assert share[1] == 0.0 and dist[1] > 1.0
    assert np.isnan(share[2]) and np.isnan(dist[2])
