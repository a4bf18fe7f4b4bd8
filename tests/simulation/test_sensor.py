import numpy as np
import pytest

from artrack.simulation.sensor import BodySurface, StereoCamera, render_points, subject_frame, subsample


def _wall(z0):
    """A wall facing the default camera (at the origin looking down +Z) at depth z0."""
    return BodySurface(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0),
                       plane_p=np.array([[0.0, 0.0, z0]]), plane_n=np.array([[0.0, 0.0, -1.0]]))


CAM = StereoCamera.from_look_at((0, 0, 0), (0, 0, 1), sigma_disparity=0.05)


@pytest.mark.parametrize("z0", [2.0, 4.0])
def test_depth_noise_matches_stereo_formula(z0):
    rng = np.random.default_rng(0)
    box = (np.array([-0.5, -0.5, z0 - 0.5]), np.array([0.5, 0.5, z0 + 0.5]))
    pts = render_points(_wall(z0), CAM, rng, dropout=0.0, roi_box=box)
    depth = CAM.to_camera(pts)[:, 2]
    expected = z0 ** 2 * 0.05 / (CAM.fx * CAM.baseline)
    assert len(depth) > 2000
    assert np.std(depth - z0) == pytest.approx(expected, rel=0.10)
    assert abs(np.mean(depth - z0)) < 3 * expected / np.sqrt(len(depth)) + 1e-9


def test_occluded_surfaces_produce_no_points():
    rng = np.random.default_rng(1)
    surf = BodySurface(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0),
                       sphere_c=np.array([[0.0, 0.0, 2.0], [0.0, 0.0, 3.0]]), sphere_r=np.array([0.3, 0.1]))
    pts = render_points(surf, CAM, rng, dropout=0.0, noise=False)
    assert len(pts) > 100
    near_hidden = np.linalg.norm(pts - [0, 0, 3.0], axis=1) < 0.15
    assert not np.any(near_hidden)
    np.testing.assert_allclose(np.linalg.norm(pts - [0, 0, 2.0], axis=1), 0.3, atol=1e-9)


def test_camera_looks_at_the_subject_from_the_front():
    P = np.array([[0, 1.0, 0], [0.2, 1.4, 0], [-0.2, 1.4, 0]])
    centre, forward, chest = subject_frame(P, ["pelvis", "l_shoulder", "r_shoulder"])
    np.testing.assert_allclose(forward, [0, 0, 1], atol=1e-12)
    assert chest == pytest.approx(1.3)
    cam = StereoCamera.looking_at(P, ["pelvis", "l_shoulder", "r_shoulder"])
    np.testing.assert_allclose(cam.centre, [0, 1.3, 3.0], atol=1e-12)
    uvz = cam.project(np.array([[0, 1.3, 0.0]]))[0]
    assert uvz[0] == pytest.approx(cam.cx) and uvz[1] == pytest.approx(cam.cy) and uvz[2] == pytest.approx(3)
    # image up is world up: a higher point has a smaller v
    assert cam.project(np.array([[0, 1.6, 0.0]]))[0, 1] < cam.cy


def test_subsample_and_determinism():
    rng = np.random.default_rng(0)
    P = rng.normal(size=(5000, 3))
    assert subsample(P, 1000, np.random.default_rng(3)).shape == (1000, 3)
    v = subsample(P, 1000, np.random.default_rng(3), method="voxel")
    assert 500 < len(v) <= 1000
    np.testing.assert_array_equal(subsample(P, 10, np.random.default_rng(5)), subsample(P, 10, np.random.default_rng(5)))
    with pytest.raises(ValueError, match="method"):
        subsample(P, 10, rng, method="grid")


def test_simulated_frame_is_deterministic_and_cropped():
    from artrack.core.humans import default_motion
    from artrack.simulation.sensor import simulate_sequence
    m = default_motion(n_frames=4)
    pos = m.positions()
    cam = StereoCamera.looking_at(pos[0], m.skeleton.joint_names)
    a = simulate_sequence(m.skeleton, m.theta[:2], cam, 7, 300, outliers=0.0)
    b = simulate_sequence(m.skeleton, m.theta[:2], cam, 7, 300, outliers=0.0)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
        assert x.shape == (300, 3)
        assert x[:, 1].min() > 0.02  # the floor at y <= 0 is cropped away
