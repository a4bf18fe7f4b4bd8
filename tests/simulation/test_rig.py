"""Several simulated cameras where one cannot film the whole motion within a depth camera's range."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from artrack.core.humans import default_motion
from artrack.core.kinematics import forward_kinematics
from artrack.errors import ArgumentError
from artrack.simulation.framing import frame_path, visible_fraction
from artrack.simulation.rig import (MAX_CAMERAS, SENSOR_RANGE_M, OutOfRangeWarning, camera_distances,
                                    check_cameras, describe_cameras, film, place_cameras, seen_fraction)


def _walk(length: float, frames: int = 40):
    m = default_motion(frames)
    P = forward_kinematics(m.skeleton, m.theta)
    P = P + np.linspace(0, length, len(P))[:, None, None] * np.array([1.0, 0.0, 0.0])
    return m.skeleton, P, m.skeleton.joint_names


def _whole_within(cam, P, R=SENSOR_RANGE_M):
    """(T,) bool: the camera sees every point of the frame, each within R."""
    return np.all(np.isfinite(camera_distances(cam, P, R)), axis=1)


def test_a_standing_subject_keeps_todays_single_camera():
    _, P, names = _walk(0.0)
    cams, where = place_cameras(P, names)
    cam, old = frame_path(P, names)
    assert len(cams) == 1 and where["mode"] == old["mode"] == "front" and where["n_cameras"] == 1
    for k in ("width", "height", "fx", "fy", "cx", "cy", "baseline", "sigma_disparity"):
        assert getattr(cams[0], k) == getattr(cam, k)
    np.testing.assert_array_equal(cams[0].position, cam.position)
    np.testing.assert_array_equal(cams[0].rotation, cam.rotation)
    for k in old:  # today's record, its keys unchanged
        assert where[k] == old[k]
    assert where["max_distance_m"] <= SENSOR_RANGE_M and where["uncovered_frames"] == []
    assert not where["range_limited"]


def test_a_straight_8m_walk_gets_several_cameras_each_within_range():
    _, P, names = _walk(8.0)
    cams, where = place_cameras(P, names)
    assert where["mode"] == "rig" and len(cams) == where["n_cameras"] > 1
    assert where["range_limited"] and where["uncovered_frames"] == []
    assert where["max_distance_m"] <= SENSOR_RANGE_M
    whole = np.stack([_whole_within(c, P) for c in cams])
    assert whole.any(axis=0).all()  # every frame filmed whole, within range, by at least one camera
    assert [e["frames_filmed"] for e in where["cameras"]] == [int(w.sum()) for w in whole]
    # the cameras stand beside the path (looking across it, horizontally), on both sides
    for c in cams:
        assert abs(c.rotation[:, 2] @ np.array([1.0, 0.0, 0.0])) < 0.05 and abs(c.rotation[1, 2]) < 1e-9
    sides = {np.sign(c.position[2] - P[..., 2].mean()) for c in cams}
    assert sides == {-1.0, 1.0}
    # fewest: one pair fewer cannot do it
    with pytest.warns(OutOfRangeWarning, match="filmed whole by no camera"):
        place_cameras(P, names, cameras=len(cams) - 2)
    assert seen_fraction(cams, P, SENSOR_RANGE_M).min() == 1.0


def test_one_camera_on_a_long_walk_is_todays_with_a_warning_naming_distance_and_range():
    _, P, names = _walk(8.0)
    with pytest.warns(OutOfRangeWarning, match=r"stands \d+\.\d m .* range of 4\.5 m"):
        cams, where = place_cameras(P, names, cameras=1)
    cam, old = frame_path(P, names)
    assert where["mode"] == "side" and len(cams) == 1
    np.testing.assert_array_equal(cams[0].position, cam.position)
    assert where["max_distance_m"] > SENSOR_RANGE_M


@pytest.mark.parametrize("n", [2, 3, 5])
def test_a_forced_count_gives_that_many_cameras(n):
    _, P, names = _walk(3.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OutOfRangeWarning)
        cams, where = place_cameras(P, names, cameras=n)
    assert len(cams) == n == where["n_cameras"] == len(where["cameras"]) and where["mode"] == "rig"
    assert len(describe_cameras(where)) == n
    assert describe_cameras(where)[n - 1].startswith(f"camera {n} of {n} at (")


@pytest.mark.parametrize("bad", [0, -1, "x", MAX_CAMERAS + 1, "9", 2.5, True, None])
def test_a_bad_count_is_an_argument_error_naming_the_option(bad):
    with pytest.raises(ArgumentError, match="--cameras"):
        check_cameras(bad)


def test_counts_are_read_from_text():
    assert check_cameras("auto") == "auto" and check_cameras(" AUTO ") == "auto"
    assert check_cameras("3") == 3 and check_cameras(np.int64(8)) == 8


def test_the_fused_cloud_has_k_points_and_each_cameras_points_are_within_range():
    model, P, names = _walk(8.0, frames=6)
    cams, where = place_cameras(P, names)
    clouds = film(model, P, cams, np.random.SeedSequence(0), 300, within=SENSOR_RANGE_M)
    assert len(clouds) == len(P) and all(c.shape == (300, 3) for c in clouds)
    again = film(model, P, cams, np.random.SeedSequence(0), 300, within=SENSOR_RANGE_M)
    for a, b in zip(clouds, again):
        np.testing.assert_array_equal(a, b)
    # every point is within range of some camera (outliers are drawn in the crop box: allow 1 % + rounding)
    centres = np.stack([c.centre for c in cams])
    for c in clouds:
        near = np.min(np.linalg.norm(c[:, None] - centres[None], axis=2), axis=1)
        assert np.mean(near > SENSOR_RANGE_M) <= 0.02


def test_one_camera_films_as_simulate_sequence():
    from artrack.simulation.sensor import simulate_sequence

    model, P, names = _walk(0.0, frames=3)
    cams, _ = place_cameras(P, names)
    a = film(model, P, cams, np.random.SeedSequence(4), 200)
    b = simulate_sequence(model, None, cams[0], np.random.SeedSequence(4), 200, positions=P)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


def test_seen_fraction_of_one_camera_is_visible_fraction():
    _, P, names = _walk(8.0)
    cam, _ = frame_path(P, names)
    front = type(cam).looking_at(P, names)
    np.testing.assert_array_equal(seen_fraction([front], P), visible_fraction(front, P))


def test_a_clip_of_a_long_walk_is_filmed_by_the_rig_with_the_full_skin():
    from artrack.tracking.clip import prepare_clip
    from artrack.tracking.likelihood_settings import ray_noise
    from artrack.tracking.config import TrackConfig

    from dataclasses import replace

    m = default_motion(8)
    theta = m.theta.copy()
    theta[:, m.skeleton.dof_index("pelvis.Tx")] += np.linspace(0.0, 8.0, len(theta))
    walk = replace(m, theta=theta)
    clip = prepare_clip(walk, points=200)
    assert clip.placement["mode"] == "rig" and len(clip.cameras) == clip.placement["n_cameras"] > 1
    assert clip.skin == "full" and clip.camera_centre is None and clip.camera is clip.cameras[0]
    assert all(len(p) == 200 for p in clip.points)
    assert clip.visible.min() == 1.0
    assert ray_noise(clip, TrackConfig(rays="camera"), None) == 0.0  # fused clouds: no single ray
    with pytest.warns(OutOfRangeWarning):
        single = prepare_clip(walk, points=200, cameras=1)
    assert single.skin == "half" and len(single.cameras) == 1 and single.camera_centre is not None


def test_a_standing_clip_is_filmed_as_today():
    from artrack.simulation.sensor import simulate_sequence
    from artrack.core.humans import ground_truth_positions
    from artrack.tracking.clip import prepare_clip

    m = default_motion(4)
    clip = prepare_clip(m, points=150, sensor_seed=3)
    pos = ground_truth_positions(m, clip.model)
    cam, where = frame_path(pos, clip.model.joint_names)
    old = simulate_sequence(clip.model, None, cam, np.random.SeedSequence(3), 150, positions=pos)
    assert clip.skin == "half" and clip.cameras == (clip.camera,)
    np.testing.assert_array_equal(clip.camera_centre, cam.centre)
    for a, b in zip(clip.points, old):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(clip.visible, visible_fraction(cam, pos))
    with pytest.raises(ArgumentError, match="not both"):
        prepare_clip(m, camera=cam, cameras=2)
