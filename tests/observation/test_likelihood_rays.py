"""The depth noise along each point's ray (``depth_noise`` κ: σ_z = κ R²): exact cases, the kernel against
its reference, invariants, the bound that keeps the pruning exact, and the bias it removes."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from artrack.core.humans import default_human as default_skeleton
from artrack.errors import ArgumentError
from artrack.observation.likelihood import (HalfCylinderLikelihood, log_likelihood_segments, ray_gains,
                                       skin_distance_squared)

# One bone along +X from the origin, length 1, radius 0.1; the camera 10 m away along +Z, above the bone's
# middle, so that a point at x = 0.5, y = 0 lies on a ray straight down -Z (perpendicular to the bone).
A = np.zeros((1, 1, 3))
E = np.array([[[1.0, 0.0, 0.0]]])
R = np.array([0.1])
CAM = np.array([0.5, 0.0, 10.0])
SIGMA = 0.05


def d2(point, gain):
    return float(skin_distance_squared(A, E, R, np.array([point]), CAM, "half", np.array([gain]))[0, 0])


def d2_paper(point):
    return float(skin_distance_squared(A, E, R, np.array([point]), CAM)[0, 0])


@pytest.mark.parametrize("z, behind", [
    (0.30, -0.20),    # in front of the visible wall, on its ray
    (0.10, 0.0),      # on the skin
    (0.04, 0.06),     # inside, camera side
    (-0.05, 0.15),    # inside, hidden half: the paper's distance is to a silhouette line
    (-0.30, 0.40),    # behind the bone: its ray entered the wall at z = 0.1
])
def test_on_the_central_ray_the_distance_is_the_depth_residual_over_the_noise(z, behind):
    """A point whose ray enters the wall at z = r was measured there: its cost is its depth residual,
    Δ² / (1 + g), on either side of the axis."""
    for g in (0.0 + 1e-9, 0.5, 4.0, 100.0):
        assert d2((0.5, 0.0, z), g) == pytest.approx(behind ** 2 / (1.0 + g), rel=1e-9, abs=1e-15)


def test_behind_the_bone_the_paper_uses_the_silhouette_the_rays_the_entry():
    p = (0.5, 0.0, -0.30)
    assert d2_paper(p) == pytest.approx(0.3 ** 2 + 0.1 ** 2)
    assert d2(p, 1e-12) == pytest.approx(0.4 ** 2)   # the entry at z = 0.1, 0.4 m up the ray


def test_a_point_beside_the_bone_is_weighed_by_its_residual_along_its_ray():
    """The ray of a point beside the bone misses it: the cost is the distance to the skin's tangent plane
    at the nearest skin point, D⁴ / (D² + g (r·w)²), with r = z − (nearest point) and w the unit ray."""
    p = np.array([0.5, 0.25, 0.0])        # beside, on the cut plane: 0.15 m from the silhouette line
    w = (p - CAM) / np.linalg.norm(p - CAM)
    r = p - np.array([0.5, 0.1, 0.0])
    D2 = r @ r
    for g in (0.3, 10.0):
        assert d2(p, g) == pytest.approx(D2 ** 2 / (D2 + g * (r @ w) ** 2), rel=1e-12)
    # the ray is nearly perpendicular to r: the weighing is small
    assert d2(p, 10.0) == pytest.approx(D2, rel=0.01)


def test_a_point_beyond_the_end_takes_the_nearer_weighed_piece():
    """Beyond the end within the radius: the end disk is 0.2 m away (r = 0.2 u), the wall's rim
    √(0.2² + 0.05²) (r = 0.2 u − 0.05 z); each is weighed by its own residual along the ray, the smaller
    counts."""
    p = np.array([1.2, 0.0, 0.05])
    w = (p - CAM) / np.linalg.norm(p - CAM)
    g = 2.0
    cap = 0.04 ** 2 / (0.04 + g * (0.2 * w[0]) ** 2)
    wall = 0.0425 ** 2 / (0.0425 + g * (0.2 * w[0] - 0.05 * w[2]) ** 2)
    assert d2(p, g) == pytest.approx(min(cap, wall), rel=1e-12)
    assert d2_paper(p) == pytest.approx(0.04)


def test_ray_gains_is_the_depth_variance_over_sigma_squared():
    pts = np.array([[0.0, 0.0, 0.0], [0.0, 3.0, 10.0], [4.0, 0.0, 10.0]])
    g = ray_gains(pts, CAM, 0.002, SIGMA)
    R2 = np.sum((pts - CAM) ** 2, axis=1)
    np.testing.assert_allclose(g, (0.002 * R2) ** 2 / SIGMA ** 2, rtol=1e-15)
    assert g[1] == pytest.approx((0.002 * 9.25) ** 2 / SIGMA ** 2)


def _random_scene(rng, n, b, k):
    a = rng.uniform(-1, 1, (1, b, 3)) + rng.normal(0, 0.05, (n, b, 3))
    e = a + rng.normal(0, 0.4, (1, b, 3)) + rng.normal(0, 0.05, (n, b, 3))
    radii = rng.uniform(0.01, 0.2, b)
    cam = rng.uniform(-4, 4, 3) * np.array([1.0, 1.0, 0.0]) + np.array([0.0, 0.0, rng.uniform(3, 12)])
    return a, e, radii, rng.uniform(-1.5, 1.5, (k, 3)), cam


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2 ** 31), tau=st.floats(0.02, 0.5), kappa=st.floats(1e-4, 0.05),
       n=st.integers(1, 20), b=st.integers(1, 5), k=st.integers(1, 60))
def test_kernel_equals_reference_with_depth_noise(seed, tau, kappa, n, b, k):
    a, e, radii, pts, cam = _random_scene(np.random.default_rng(seed), n, b, k)
    ref = log_likelihood_segments(a, e, radii, pts, cam, SIGMA, tau, backend="numpy", depth_noise=kappa)
    fast = log_likelihood_segments(a, e, radii, pts, cam, SIGMA, tau, backend="numba", depth_noise=kappa)
    np.testing.assert_allclose(fast, ref, rtol=1e-9, atol=1e-9)
    assert np.all(ref <= 0) and np.all(ref >= -k * tau ** 2 / (2 * SIGMA ** 2) - 1e-9)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2 ** 31), g=st.floats(0.0, 1e3), n=st.integers(1, 4), b=st.integers(1, 4),
       k=st.integers(1, 40))
def test_the_weighed_distance_is_at_least_the_euclidean_over_the_noise(seed, g, n, b, k):
    """D_w² ≥ D² / (1 + g): what lets the kernel skip the pairs farther than τ √(1 + g) (exact pruning)."""
    a, e, radii, pts, cam = _random_scene(np.random.default_rng(seed), n, b, k)
    gain = np.full(k, g)
    dw = skin_distance_squared(a, e, radii, pts, cam, "half", gain)
    de = skin_distance_squared(a, e, radii, pts, cam, "half")
    assert np.all(dw >= de / (1.0 + g) * (1 - 1e-9) - 1e-12)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2 ** 31), n=st.integers(1, 4), b=st.integers(1, 4), k=st.integers(1, 40))
def test_ray_likelihood_is_unchanged_by_a_rigid_motion_of_the_whole_scene(seed, n, b, k):
    rng = np.random.default_rng(seed)
    a, e, radii, pts, cam = _random_scene(rng, n, b, k)
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    Rm = q * np.sign(np.diag(r))
    Rm = Rm if np.linalg.det(Rm) > 0 else -Rm
    t = rng.normal(size=3)
    for backend in ("numpy", "numba"):
        ref = log_likelihood_segments(a, e, radii, pts, cam, SIGMA, 0.3, backend=backend, depth_noise=0.01)
        moved = log_likelihood_segments(a @ Rm.T + t, e @ Rm.T + t, radii, pts @ Rm.T + t, Rm @ cam + t,
                                        SIGMA, 0.3, backend=backend, depth_noise=0.01)
        np.testing.assert_allclose(moved, ref, rtol=1e-7, atol=1e-8)


def test_kernel_equals_reference_on_a_body_with_many_particles():
    """The filter's case: hundreds of particles around one pose of the default skeleton, a far camera."""
    sk = default_skeleton()
    rng = np.random.default_rng(3)
    from artrack.core.kinematics import forward_kinematics
    theta = sk.clip(rng.normal(0, 0.05, (300, sk.n_dof)))
    pos = forward_kinematics(sk, theta)
    a, e = pos[:, sk.bones[:, 0]], pos[:, sk.bones[:, 1]]
    pts = pos[0, rng.integers(0, sk.n_joints, 500)] + rng.normal(0, 0.08, (500, 3))
    cam = pos[0].mean(axis=0) + np.array([0.0, 0.0, 8.0])
    ref = log_likelihood_segments(a, e, sk.radii, pts, cam, 0.10, 0.25, backend="numpy", depth_noise=0.0016)
    fast = log_likelihood_segments(a, e, sk.radii, pts, cam, 0.10, 0.25, backend="numba", depth_noise=0.0016)
    np.testing.assert_allclose(fast, ref, rtol=1e-9)


def _noisy_limb(rng, k, depth_sigma):
    """k points of the visible half of a vertical limb (radius 7 cm) 8.3 m from the camera, moved along
    their rays by the depth noise."""
    cam = np.array([0.0, 0.0, 8.3])
    r, L = 0.07, 0.45
    x = rng.uniform(-0.98 * r, 0.98 * r, k)
    P = np.stack([x, rng.uniform(0.02, L - 0.02, k), np.sqrt(r * r - x * x)], axis=1)
    w = (P - cam) / np.linalg.norm(P - cam, axis=1, keepdims=True)
    return P + w * rng.normal(size=(k, 1)) * depth_sigma, cam, r, L


def test_depth_noise_no_longer_pulls_a_far_limb_towards_the_camera():
    """With the paper's distance a point scattered behind a limb's axis is explained by its silhouette,
    more cheaply than one scattered as far in front: the likelihood's peak moves towards the camera. Along
    the rays, it stays on the limb."""
    rng = np.random.default_rng(0)
    kappa = 0.0016
    pts, cam, r, L = _noisy_limb(rng, 20000, kappa * 8.3 ** 2)
    shifts = np.linspace(-0.05, 0.05, 51)   # towards the camera (+z)
    a = np.zeros((51, 1, 3))
    a[:, 0, 2] = shifts
    e = a.copy()
    e[:, 0, 1] = L
    peaks = {}
    for k in (0.0, kappa):
        ll = log_likelihood_segments(a, e, np.array([r]), pts, cam, 0.10, 0.25, depth_noise=k)
        peaks[k] = shifts[np.argmax(ll)]
    assert peaks[0.0] >= 0.01
    assert abs(peaks[kappa]) <= 0.004


def test_bad_depth_noise_is_named():
    with pytest.raises(ArgumentError, match="depth_noise"):
        log_likelihood_segments(A, E, R, np.zeros((1, 3)), CAM, depth_noise=-1.0)
    with pytest.raises(ArgumentError, match="depth_noise"):
        log_likelihood_segments(A, E, R, np.zeros((1, 3)), CAM, depth_noise=float("nan"))
    with pytest.raises(TypeError, match="depth_noise"):
        log_likelihood_segments(A, E, R, np.zeros((1, 3)), CAM, depth_noise=True)
    with pytest.raises(ArgumentError, match="half skin"):
        log_likelihood_segments(A, E, R, np.zeros((1, 3)), None, skin="full", depth_noise=0.001)
    sk = default_skeleton()
    with pytest.raises(ArgumentError, match="depth_noise"):
        HalfCylinderLikelihood(sk, CAM, depth_noise=-0.1)


def test_the_skeleton_likelihood_passes_it_on():
    sk = default_skeleton()
    lik = HalfCylinderLikelihood(sk, CAM, depth_noise=0.002)
    assert lik.depth_noise == 0.002 and "depth_noise=0.002" in repr(lik)
    rng = np.random.default_rng(1)
    theta = sk.clip(rng.normal(0, 0.1, (4, sk.n_dof)))
    pts = rng.normal(0, 0.5, (50, 3))
    paper = HalfCylinderLikelihood(sk, CAM)
    assert not np.allclose(lik(theta, pts), paper(theta, pts))
    ref = HalfCylinderLikelihood(sk, CAM, depth_noise=0.002, backend="numpy")
    np.testing.assert_allclose(lik(theta, pts), ref(theta, pts), rtol=1e-9)
    # no points: no evidence, either way
    np.testing.assert_array_equal(lik(theta, np.zeros((0, 3))), np.zeros(4))
