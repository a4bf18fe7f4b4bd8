import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from artrack.bench.data import shared_data_dir
from artrack.observation.likelihood import HalfCylinderLikelihood, log_likelihood_segments, skin_distance_squared

# One bone along +X from the origin, length 1, radius 0.1, camera far along +Z.
A = np.zeros((1, 1, 3))
E = np.array([[[1.0, 0.0, 0.0]]])
R = np.array([0.1])
CAM = np.array([0.0, 0.0, 10.0])


def d(point):
    return float(np.sqrt(skin_distance_squared(A, E, R, np.array([point]), CAM)[0, 0]))


@pytest.mark.parametrize("point, expected", [
    ((0.5, 0.0, 0.3), 0.2),                     # in front of the visible wall
    ((0.5, 0.0, 0.1), 0.0),                     # on the skin
    ((0.5, 0.0, 0.04), 0.06),                   # inside, camera side: to the wall
    ((0.02, 0.0, 0.04), 0.02),                  # inside, near the end disk
    ((1.3, 0.0, 0.05), 0.3),                    # beyond the end, within the radius: to the cap
    ((1.3, 0.0, 0.4), np.hypot(0.3, 0.3)),      # beyond the end, outside: to the rim
    ((0.5, 0.0, -0.3), np.hypot(0.3, 0.1)),     # behind the bone: to a silhouette line
    ((0.5, 0.3, 0.0), 0.2),                     # beside, on the cut plane: to the silhouette
    ((0.5, 0.0, -0.05), np.hypot(0.05, 0.1)),   # inside, hidden half: to a silhouette line
    ((0.5, 0.0, 0.0), 0.1),                     # on the axis
])
def test_hand_computed_geometry(point, expected):
    assert d(point) == pytest.approx(expected, abs=1e-8)


def test_kernel_matches_reference_on_hand_cases():
    pts = np.array([[0.5, 0, 0.3], [1.3, 0, 0.4], [0.5, 0, -0.3], [5, 5, 5]])
    ref = log_likelihood_segments(A, E, R, pts, CAM, 0.03, 0.25, backend="numpy")
    fast = log_likelihood_segments(A, E, R, pts, CAM, 0.03, 0.25, backend="numba")
    expected = -(0.2 ** 2 + 3 * 0.25 ** 2) / (2 * 0.03 ** 2)  # three points are capped at tau
    assert ref[0] == pytest.approx(expected, rel=1e-12)
    assert fast[0] == pytest.approx(expected, rel=1e-12)


def test_empty_cloud_carries_no_evidence():
    out = log_likelihood_segments(np.zeros((3, 1, 3)), np.ones((3, 1, 3)), R, np.zeros((0, 3)), CAM)
    assert out.shape == (3,) and np.all(out == 0)


def test_bad_input_names_the_problem():
    with pytest.raises(ValueError, match="points"):
        log_likelihood_segments(A, E, R, np.array([[np.nan, 0, 0]]), CAM)
    with pytest.raises(ValueError, match="radii"):
        log_likelihood_segments(A, E, np.array([0.1, 0.2]), np.zeros((1, 3)), CAM)
    with pytest.raises(ValueError, match="sigma"):
        log_likelihood_segments(A, E, R, np.zeros((1, 3)), CAM, sigma=0)
    with pytest.raises(ValueError, match="backend"):
        log_likelihood_segments(A, E, R, np.zeros((1, 3)), CAM, backend="cuda")


coords = st.floats(-1.5, 1.5, allow_nan=False)


def _random_scene(rng, n, b, k, r_min=0.0):
    """n particles' b random bones (starts, ends), their radii, k points and a camera centre."""
    a = rng.uniform(-1, 1, (n, b, 3))
    e = a + rng.normal(0, 0.4, (n, b, 3))
    radii = rng.uniform(r_min, 0.2, b)
    return a, e, radii, rng.uniform(-1.5, 1.5, (k, 3)), rng.uniform(-4, 4, 3)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2 ** 31), tau=st.floats(0.01, 0.5), n=st.integers(1, 6), b=st.integers(1, 5),
       k=st.integers(1, 60))
def test_kernel_equals_reference_random(seed, tau, n, b, k):
    a, e, radii, pts, cam = _random_scene(np.random.default_rng(seed), n, b, k)
    ref = log_likelihood_segments(a, e, radii, pts, cam, 0.05, tau, backend="numpy")
    fast = log_likelihood_segments(a, e, radii, pts, cam, 0.05, tau, backend="numba")
    np.testing.assert_allclose(fast, ref, rtol=1e-5, atol=1e-9)
    # thresholding: every point costs at most tau^2
    assert np.all(ref >= -k * tau ** 2 / (2 * 0.05 ** 2) - 1e-9) and np.all(ref <= 0)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2 ** 31), n=st.integers(1, 4), b=st.integers(1, 4), k=st.integers(1, 40))
def test_likelihood_is_unchanged_by_a_rigid_motion_of_the_whole_scene(seed, n, b, k):
    """Skin, points and camera moved together: the same distances, so the same log-likelihood
    (both backends)."""
    rng = np.random.default_rng(seed)
    a, e, radii, pts, cam = _random_scene(rng, n, b, k, r_min=0.01)
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    Rm = q * np.sign(np.diag(r))
    Rm = Rm if np.linalg.det(Rm) > 0 else -Rm  # a rotation
    t = rng.normal(size=3)
    for backend in ("numpy", "numba"):
        ref = log_likelihood_segments(a, e, radii, pts, cam, 0.05, 0.3, backend=backend)
        moved = log_likelihood_segments(a @ Rm.T + t, e @ Rm.T + t, radii, pts @ Rm.T + t, Rm @ cam + t,
                                        0.05, 0.3, backend=backend)
        np.testing.assert_allclose(moved, ref, rtol=1e-7, atol=1e-8)


@settings(max_examples=40, deadline=None)
@given(p=st.tuples(coords, coords, coords))
def test_distance_is_non_negative_and_zero_on_the_visible_skin(p):
    d2 = skin_distance_squared(A, E, R, np.array([p]), CAM)[0, 0]
    assert d2 >= 0
    # The point on the visible wall straight above p along +Z is on the skin.
    s = min(max(p[0], 0.0), 1.0)
    phi = np.arctan2(p[1], 0.5)
    on = (s, 0.1 * np.sin(phi), 0.1 * np.cos(phi))
    assert skin_distance_squared(A, E, R, np.array([on]), CAM)[0, 0] < 1e-20


def _wave():
    d = shared_data_dir()
    if d is None:
        pytest.skip("shared data folder absent")
    from artrack.core import humans
    from artrack.io import read_bvh
    motion = read_bvh(d / "bandai" / "wave-both-hands_normal_001.bvh")
    model = humans.tracking_skeleton(motion)
    return motion, model, humans.ground_truth_positions(motion, model)


def test_true_pose_beats_any_limb_moved_5cm():
    from artrack.simulation.sensor import StereoCamera, simulate_points_from_positions
    motion, model, truth = _wave()
    camera = StereoCamera.looking_at(truth[0], model.joint_names)
    like = HalfCylinderLikelihood(model, camera.centre)
    names = model.joint_names
    arms = [["l_elbow", "l_wrist"], ["l_wrist"], ["r_elbow", "r_wrist"], ["r_wrist"]]
    legs = [["l_knee", "l_ankle"], ["r_knee", "r_ankle"], ["l_ankle"], ["r_ankle"]]
    dirs = np.array([[1, 0, 0], [-1, 0, 0], [0, 0, 1], [0, 0, -1], [0, 1, 0], [0, -1, 0]], float)
    for t in (30, 100, 170):
        rng = np.random.default_rng(t)
        pts = simulate_points_from_positions(model, truth[t], camera, rng)
        moved = []
        # Legs: horizontal moves only. A vertical move of a vertical leg slides it
        # along its own axis, which the feet-less models cannot see reliably.
        for limbs, ds in ((arms, dirs), (legs, dirs[:4])):
            for limb in limbs:
                idx = [names.index(n) for n in limb]
                for dvec in ds:
                    p = truth[t].copy()
                    p[idx] += 0.05 * dvec
                    moved.append(p)
        ll = like.log_likelihood_positions(np.concatenate([truth[t][None], np.array(moved)]), pts)
        assert np.all(ll[0] > ll[1:]), (t, np.argmin(ll[0] - ll[1:]), ll[0], ll[1:].max())


#: each limb as (the joint it turns about, the point at its end)
LIMBS = {"left arm": ("l_shoulder", "l_wrist"), "right arm": ("r_shoulder", "r_wrist"),
         "left forearm": ("l_elbow", "l_wrist"), "right forearm": ("r_elbow", "r_wrist"),
         "left leg": ("l_hip", "l_ankle"), "right leg": ("r_hip", "r_ankle"),
         "left shin": ("l_knee", "l_ankle"), "right shin": ("r_knee", "r_ankle"),
         "head": ("neck", "head"), "torso": ("spine", "neck")}


def _limb_turned(model, P, root, end, dist, n_dirs):
    """Poses (n_dirs, J, 3): the limb below ``root`` turned rigidly about it so that ``end`` moves ``dist``.

    The turn axes are spread evenly around the circle perpendicular to
    root -> end, so the end moves in every direction across the limb; bone
    lengths are kept, so each is a valid pose of the skeleton.
    """
    names = list(model.joint_names)
    r, e = names.index(root), names.index(end)
    below = [j for j in range(model.n_joints) if j != r and model.is_ancestor[r, j]]
    u = P[e] - P[r]
    length = np.linalg.norm(u)
    u = u / length
    a1 = np.cross(u, [0.0, 1.0, 0.0]) if abs(u[1]) < 0.9 else np.cross(u, [1.0, 0.0, 0.0])
    a1 /= np.linalg.norm(a1)
    a2 = np.cross(u, a1)
    phi = 2 * np.arcsin(dist / (2 * length))  # the chord of the end's arc is dist
    out = []
    for ang in np.arange(n_dirs) * 2 * np.pi / n_dirs:
        k = np.cos(ang) * a1 + np.sin(ang) * a2
        K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        rot = np.eye(3) + np.sin(phi) * K + (1 - np.cos(phi)) * K @ K  # Rodrigues
        Q = P.copy()
        Q[below] = (P[below] - P[r]) @ rot.T + P[r]
        out.append(Q)
    return np.array(out)


def test_true_pose_beats_any_limb_turned_5cm_on_a_body_with_the_models_limb_radii():
    """Every limb (arms, forearms, legs, shins, head, torso), turned about its joint so its end moves
    5 cm in any of 8 directions, on 21 frames: the true pose always has the higher likelihood.

    The simulated body keeps its own head sphere and ellipsoid torso, so the
    skin is still not the body; only the limbs' radii equal the model's. (With
    the default body, 15 % thicker, turns of the left limbs *toward* the camera
    can win by a few nats: surface points in front of the skin pull it forward.)
    """
    from artrack.simulation.sensor import StereoCamera, simulate_points_from_positions
    motion, model, truth = _wave()
    camera = StereoCamera.looking_at(truth[0], model.joint_names)
    like = HalfCylinderLikelihood(model, camera.centre)
    for t in range(0, motion.n_frames, 10):
        pts = simulate_points_from_positions(model, truth[t], camera, np.random.default_rng(t), radius_scale=1.0)
        for limb, (root, end) in LIMBS.items():
            turned = _limb_turned(model, truth[t], root, end, 0.05, 8)
            e = model.joint_names.index(end)
            assert np.allclose(np.linalg.norm(turned[:, e] - truth[t][e], axis=1), 0.05)
            par = np.asarray(model.parents[1:])
            seg = np.linalg.norm(turned[:, 1:] - turned[:, par], axis=2)  # every parent -> child length kept
            assert np.allclose(seg, np.linalg.norm(truth[t][1:] - truth[t][par], axis=1))
            ll = like.log_likelihood_positions(np.concatenate([truth[t][None], turned]), pts)
            assert np.all(ll[0] > ll[1:]), (t, limb, ll[0] - ll[1:])


def test_class_theta_and_positions_agree():
    from artrack.core.humans import default_human
    from artrack.core.kinematics import forward_kinematics
    sk = default_human()
    rng = np.random.default_rng(1)
    theta = sk.clip(rng.normal(0, 0.2, (5, sk.n_dof)) + sk.zero_pose())
    theta[:, 1] = 0.95
    pos = forward_kinematics(sk, theta)
    pts = pos[0].reshape(-1, 3)[:10] + 0.05
    like = HalfCylinderLikelihood(sk, camera_centre=(0, 1.2, 3))
    np.testing.assert_allclose(like.log_likelihood(theta, pts), like.log_likelihood_positions(pos, pts))
    ref = HalfCylinderLikelihood(sk, camera_centre=(0, 1.2, 3), backend="numpy")
    np.testing.assert_allclose(ref.log_likelihood(theta, pts), like.log_likelihood(theta, pts), rtol=1e-5)


@pytest.mark.parametrize("spread", [0.0, 0.03, 0.3])
def test_kernel_equals_reference_many_particles(spread):
    # Several particle blocks, particles of very different spread around one pose
    # (the pruning bound and the sorted-suffix logic), points on and off the skins.
    rng = np.random.default_rng(7)
    B = 6
    a0 = rng.uniform(-0.5, 0.5, (B, 3))
    e0 = a0 + rng.normal(0, 0.3, (B, 3))
    radii = rng.uniform(0.02, 0.12, B)
    N = 300
    scale = spread * rng.uniform(0, 2, (N, 1, 1))
    a = a0 + scale * rng.normal(0, 1, (N, B, 3))
    e = e0 + scale * rng.normal(0, 1, (N, B, 3))
    t = rng.uniform(0, 1, (250, 1))
    bone = rng.integers(0, B, 250)
    pts = a0[bone] + t * (e0[bone] - a0[bone]) + rng.normal(0, 0.08, (250, 3))
    pts = np.concatenate([pts, rng.uniform(-1.5, 1.5, (50, 3))])
    cam = np.array([0.3, 0.5, 3.0])
    ref = log_likelihood_segments(a, e, radii, pts, cam, 0.03, 0.1, backend="numpy")
    fast = log_likelihood_segments(a, e, radii, pts, cam, 0.03, 0.1, backend="numba")
    np.testing.assert_allclose(fast, ref, rtol=1e-9)


def test_kernel_degenerate_bone_and_camera_on_axis():
    rng = np.random.default_rng(3)
    N = 200
    a = np.tile(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.3, 0.0, 0.0]]), (N, 1, 1))
    e = np.tile(np.array([[0.0, 0.0, 1.0], [0.5, 0.0, 0.0], [0.3, 0.5, 0.0]]), (N, 1, 1))
    a[:, 1:] += rng.normal(0, 0.02, (N, 2, 3))
    e[:, 1:] += rng.normal(0, 0.02, (N, 2, 3))
    e[::7, 1] = a[::7, 1]          # bone 1 degenerate in every 7th particle
    e[:, 2][::2] = a[:, 2][::2]    # bone 2 degenerate in half of them
    cam = np.array([0.0, 0.0, 3.0])  # on the axis line of bone 0 (all of it faces the camera)
    radii = np.array([0.1, 0.05, 0.04])
    pts = rng.uniform(-0.3, 1.2, (400, 3))
    ref = log_likelihood_segments(a, e, radii, pts, cam, 0.03, 0.15, backend="numpy")
    fast = log_likelihood_segments(a, e, radii, pts, cam, 0.03, 0.15, backend="numba")
    np.testing.assert_allclose(fast, ref, rtol=1e-9)
