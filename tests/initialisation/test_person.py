"""Finding the person in raw clouds: downsampling, the floor and up axis, clusters, bad input."""

import numpy as np
import pytest

from artrack.core.humans import default_human
from artrack.errors import PointCloudError
from artrack.initialisation.person import (PersonNotFoundError, check_frame, estimate_height, find_floor, find_person,
                                   up_rotation, voxel_downsample)
from artrack.simulation.sensor import StereoCamera, simulate_points


def _standing(sk=None):
    sk = sk or default_human()
    th = sk.zero_pose()
    th[sk.dof_index("pelvis.Ty")] = 0.95
    th[sk.dof_index("pelvis.Tx")] = 1.0
    th[sk.dof_index("l_shoulder.Rz")] = 0.3
    th[sk.dof_index("r_shoulder.Rz")] = -0.3
    return sk, th


def _person_cloud(floor=False, seed=0, n=1500):
    sk, th = _standing()
    cam = StereoCamera.from_look_at((1.0, 1.2, 3.0), (1.0, 1.0, 0.0))
    return simulate_points(sk, th, cam, np.random.default_rng(seed), n, floor=True, floor_height=0.0,
                           crop=None if floor else "auto", outliers=0.01)


def _box(rng, centre, size, n=400):
    """Points on the faces of a box (m) standing on the floor, some noise."""
    c, s = np.asarray(centre, float), np.asarray(size, float)
    u = rng.uniform(-0.5, 0.5, (n, 3)) * s
    face = rng.integers(0, 3, n)
    u[np.arange(n), face] = np.sign(rng.uniform(-1, 1, n)) * 0.5 * s[face]
    p = c + u
    p[:, 1] += 0.5 * s[1]
    return p + rng.normal(0, 0.005, p.shape)


def _wall(rng, x0, x1, z, height=2.0, n=800):
    return np.stack([rng.uniform(x0, x1, n), rng.uniform(0.0, height, n), z + rng.normal(0, 0.01, n)], axis=1)


def test_voxel_downsample_reaches_about_the_target_and_is_deterministic():
    rng = np.random.default_rng(0)
    big = np.concatenate([_person_cloud(n=20000, seed=s) for s in range(5)])
    assert len(big) > 16000
    small = voxel_downsample(big, 1500)
    assert 0.75 * 1500 <= len(small) <= 1500
    np.testing.assert_array_equal(small, voxel_downsample(big, 1500))
    few = rng.normal(size=(100, 3))
    assert voxel_downsample(few, 1500) is few or np.array_equal(voxel_downsample(few, 1500), few)
    # centroids stay inside the cloud's box
    assert np.all(small.min(axis=0) >= big.min(axis=0) - 1e-9) and np.all(small.max(axis=0) <= big.max(axis=0) + 1e-9)


@pytest.mark.parametrize("up", ["y", "z", "-y"])
def test_up_rotation_is_a_rotation_taking_up_to_plus_y(up):
    from artrack.initialisation.person import UP_AXES

    R = up_rotation(UP_AXES[up])
    np.testing.assert_allclose(R @ np.asarray(UP_AXES[up]), [0.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_floor_is_found_for_y_up_and_z_up_data_and_missing_when_cropped():
    pts = _person_cloud(floor=True)
    f = find_floor(pts, np.random.default_rng(0))
    assert f is not None and f.axis == "y" and abs(f.offset) < 0.03 and f.normal[1] > 0.99
    zup = pts @ up_rotation([0.0, 0.0, 1.0])  # rows: canonical -> a frame where +Z is up
    fz = find_floor(zup, np.random.default_rng(0))
    assert fz is not None and fz.axis == "z"
    assert find_floor(_person_cloud(floor=False), np.random.default_rng(0)) is None


def test_person_is_found_among_clutter_and_its_height_measured():
    rng = np.random.default_rng(3)
    person = _person_cloud(floor=True)
    clutter = np.concatenate([_box(rng, (-0.5, 0.0, 0.0), (0.6, 0.7, 0.5)),
                              _wall(rng, -1.5, 0.0, -1.2), rng.uniform([-2, 0, -2], [3, 2, 1], (30, 3))])
    cloud = np.concatenate([person, clutter])
    f = find_floor(cloud, rng)
    assert f is not None and f.axis == "y"
    C, info = find_person(cloud, f.offset)
    assert abs(np.median(C[:, 0]) - 1.0) < 0.15 and np.all(np.abs(C[:, 0] - 1.0) < 0.6)
    assert sum(c["person"] for c in info["clusters"]) >= 1
    h = estimate_height([C], f.offset)
    assert 1.6 < h < 1.8  # the built-in human is 1.75 m; the cloud's top is its head sphere


@pytest.mark.parametrize("turn", [0.0, 90.0, 120.0])
def test_a_person_with_hanging_arms_is_not_a_wall_front_on_or_in_profile(turn):
    # the built-in motion's arms hang at the sides: seen in profile it fills its outline and its head is as
    # deep as its chest (fill 0.77, top/middle 0.95 at 120°); only its depth tells it from a wall
    from artrack.experiments.strangers import simulate_stranger
    from artrack.initialisation.person import MAX_WALL_THICKNESS, _thickness

    s = simulate_stranger(None, scale=1.1, turn_deg=turn, shift=(1.5, 0.0, -1.0), frames=2)
    C, info = find_person(s["clouds"][0], None, "stranger.npz (frame 0)")
    assert [c["person"] for c in info["clusters"]][:1] == [True]
    assert info["clusters"][0]["thickness_m"] > MAX_WALL_THICKNESS
    wall = _wall(np.random.default_rng(0), -1.0, 0.5, -1.0)
    assert _thickness(voxel_downsample(wall, voxel=0.03)) < 0.05


def test_no_person_is_a_clear_error():
    rng = np.random.default_rng(4)
    scene = np.concatenate([_box(rng, (0, 0, 0), (0.6, 0.7, 0.5)), _wall(rng, -1.0, 0.5, -1.0)])
    with pytest.raises(PersonNotFoundError, match="no cluster of a person's size"):
        find_person(scene, 0.0, "scene.npz (frame 0)")


def test_bad_frames_name_the_file_and_frame():
    with pytest.raises(PointCloudError, match=r"a.npz \(frame 0\): the frame is empty"):
        check_frame(np.zeros((0, 3)), "a.npz (frame 0)")
    with pytest.raises(PointCloudError, match=r"frame 2\): 1 point\(s\) are NaN"):
        p = np.zeros((100, 3))
        p[5, 1] = np.nan
        check_frame(p, "a.npz (frame 2)")
    with pytest.raises(PointCloudError, match="too few to show a person"):
        check_frame(np.zeros((10, 3)), "a.npz (frame 0)")
