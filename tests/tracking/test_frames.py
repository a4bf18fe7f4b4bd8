"""Issue 31, coordinates: a run's outputs in the frame of its input, the canonical frame's transform beside them."""

import numpy as np
import pytest

from artrack.core.humans import default_human
from artrack.core.kinematics import forward_kinematics
from artrack.errors import ArgumentError
from artrack.tracking.config import TrackConfig, user_config
from artrack.tracking.frames import coordinates, homogeneous, in_frame, turn_poses

from ..conftest import needs_data, random_poses

#: a camera's own frame (x right, y down, z forward) seen from a Y-up world, and a Z-up world
Y_DOWN = np.diag([1.0, -1.0, -1.0])
Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def _camera_frame(eye, target):
    """World -> camera rotation (rows: the camera's x right, y down, z forward) of a camera at ``eye``."""
    from artrack.simulation.sensor import StereoCamera

    return StereoCamera.from_look_at(eye, target).rotation.T


@pytest.mark.parametrize("M", [Y_DOWN, Z_UP, _camera_frame([1.0, 1.6, 3.0], [0.0, 1.0, 0.0])])
def test_turned_poses_are_the_turned_bodies(M):
    model = default_human()
    theta = random_poses(model, 6, seed=3)
    turned = turn_poses(model, theta, M)
    np.testing.assert_allclose(forward_kinematics(model, turned), forward_kinematics(model, theta) @ M.T, atol=1e-9)
    # only the root changes
    np.testing.assert_array_equal(turned[:, 6:], theta[:, 6:])


def test_coordinates_record_the_input_to_canonical_transform():
    c = coordinates("input", Y_DOWN)
    T = np.array(c["to_canonical"])
    assert c["frame"] == "input" and T.shape == (4, 4)
    np.testing.assert_array_equal(T, homogeneous(Y_DOWN))
    np.testing.assert_array_equal(np.array(coordinates("canonical")["to_canonical"]), np.eye(4))
    with pytest.raises(ArgumentError, match="--frame"):
        coordinates("world")
    with pytest.raises(ArgumentError, match="input, canonical"):
        TrackConfig(frame="camera")


def test_a_run_in_the_canonical_frame_is_turned_back_into_the_input_frame():
    from artrack.tracking.clip import prepare_clip
    from artrack.tracking.run import run_tracking

    clip = prepare_clip(None, 4, points=300)
    result = run_tracking(clip, user_config(particles=20, layers=1, recovery=False), 0, warm_up=False)
    R = Z_UP.T  # the input was Z up: canonical = R @ input
    back, clip_in = in_frame(result, clip, R, "input")
    assert back.metrics["coordinates"]["frame"] == "input"
    np.testing.assert_allclose(np.array(back.metrics["coordinates"]["to_canonical"])[:3, :3], R)
    np.testing.assert_allclose(back.positions @ R.T, result.positions, atol=1e-12)
    np.testing.assert_allclose(back.truth @ R.T, result.truth, atol=1e-12)
    np.testing.assert_allclose(clip_in.points[2] @ R.T, clip.points[2], atol=1e-12)
    np.testing.assert_allclose(R @ clip_in.camera_centre, clip.camera_centre, atol=1e-12)
    np.testing.assert_allclose(forward_kinematics(clip.model, back.theta), back.positions, atol=1e-9)
    assert back.metrics["error_m"] == result.metrics["error_m"]
    same, clip_c = in_frame(result, clip, R, "canonical")
    assert same.positions is result.positions and clip_c is clip
    assert same.metrics["coordinates"]["frame"] == "canonical"
    # the run folder holds the transform
    assert result.metrics["coordinates"]["frame"] == "input"  # a BVH clip: its own frame, the identity
    np.testing.assert_array_equal(np.array(result.metrics["coordinates"]["to_canonical"]), np.eye(4))


def test_the_run_folder_holds_the_transform(tmp_path):
    from artrack.io.rundir import load_run, save_run
    from artrack.tracking.clip import prepare_clip
    from artrack.tracking.run import run_tracking

    clip = prepare_clip(None, 3, points=200)
    result = run_tracking(clip, user_config(particles=10, layers=1, recovery=False), 0, warm_up=False)
    back, clip_in = in_frame(result, clip, Y_DOWN, "input")
    save_run(tmp_path / "run", back, clip_in)
    with np.load(tmp_path / "run" / "estimate.npz") as z:
        np.testing.assert_array_equal(z["to_canonical"], homogeneous(Y_DOWN))
        assert str(z["frame"]) == "input"
    run = load_run(tmp_path / "run")
    np.testing.assert_array_equal(run.to_canonical, homogeneous(Y_DOWN))
    assert run.metrics["coordinates"]["frame"] == "input"


_STRANGER = {}


def _stranger(data_dir):
    from artrack.experiments.strangers import simulate_stranger

    if not _STRANGER:
        _STRANGER.update(simulate_stranger(data_dir / "bandai" / "wave-both-hands_normal_001.bvh", turn_deg=40.0,
                                           shift=(1.5, 0.0, -1.0), frames=20, cameras=1))
    return _STRANGER


def _in(M, s):
    """The stranger's clouds, truth and camera centre in the frame ``p' = M @ (p - origin)``."""
    o = np.asarray(s["camera_centre"], float) if M is None else np.zeros(3)
    if M is None:  # the camera's own frame: its centre is the origin
        root = s["truth"][0, 0]
        M = _camera_frame(s["camera_centre"], [root[0], s["camera_centre"][1], root[2]])
    return [(c - o) @ M.T for c in s["clouds"]], (s["truth"] - o) @ M.T, M @ (s["camera_centre"] - o), M


@needs_data
@pytest.mark.slow
@pytest.mark.parametrize("frame", ["camera", "z-up"])
def test_a_stranger_in_a_camera_frame_or_z_up_is_tracked_in_that_frame(data_dir, frame):
    """The issue's check: the clouds in a camera's own frame (Y down, Z forward) or a Z-up world; the estimate
    against the truth in that same frame within 6 cm after frame 15."""
    from artrack.tracking.points import track_points

    s = _stranger(data_dir)
    clouds, truth, centre, M = _in(None if frame == "camera" else Z_UP, s)
    result, clip, init = track_points(clouds, config=user_config(particles=200), seed=0, camera_centre=centre,
                                      truth=truth, name=frame)
    assert init.up_axis == ("-y" if frame == "camera" else "z")
    ee = clip.model.end_effectors
    err = np.linalg.norm(result.positions[:, ee] - truth, axis=-1).mean(axis=1)
    assert err[15:].mean() <= 0.06, np.round(err, 3)
    # the transform beside it: the canonical frame is +Y up
    T = np.array(result.metrics["coordinates"]["to_canonical"])
    assert result.metrics["coordinates"]["frame"] == "input"
    up = T[:3, :3] @ (M @ np.array([0.0, 1.0, 0.0]))  # the world's up, in the canonical frame
    assert up[1] > np.cos(np.deg2rad(5)), up
    np.testing.assert_allclose(forward_kinematics(clip.model, result.theta), result.positions, atol=1e-9)
    # the points and the camera centre the run holds are the input's too
    assert np.linalg.norm(clip.points[3].mean(axis=0) - clouds[3].mean(axis=0)) < 0.05
    np.testing.assert_allclose(clip.camera_centre, centre, atol=1e-9)


def test_point_stream_gives_the_input_or_the_canonical_frame():
    from artrack.experiments.strangers import simulate_stranger
    from artrack.tracking.points import PointStream

    s = simulate_stranger(None, turn_deg=30.0, shift=(1.0, 0.0, 0.0), frames=3)  # the built-in motion
    clouds = [c @ Y_DOWN.T for c in s["clouds"]]  # a camera's frame: Y down
    cheap = dict(n_particles=120, layers=5, refine=False, search_points=300)
    kw = dict(config=user_config(particles=30), seed=0, camera_centre=Y_DOWN @ s["camera_centre"], init_frames=2, up="-y",
              init_options=cheap)
    stream = PointStream(clouds[:2], **kw)  # one start: it is the slow part
    assert stream.frame == "input"
    np.testing.assert_array_equal(stream.to_canonical[:3, :3], stream.rotation)
    a = stream.push(clouds[2])  # the clouds' frame: the tracker's canonical estimate turned back
    R = stream.rotation
    np.testing.assert_allclose(a.positions @ R.T, forward_kinematics(stream.model, a.theta[None])[0], atol=1e-9)
    stream.frame = "canonical"  # as PointStream(..., frame="canonical") makes it
    b = stream.push(clouds[2])
    np.testing.assert_allclose(b.positions, forward_kinematics(stream.model, b.theta[None])[0], atol=1e-9)
    with pytest.raises(ArgumentError, match="frame"):
        PointStream(clouds[:2], frame="camera", **kw)


def test_the_command_line_takes_the_output_frame(tmp_path):
    import json

    from typer.testing import CliRunner

    from artrack.cli.app import app

    from ..io.bvh_corpus import make_bvh, write

    clip = write(tmp_path, make_bvh("mixamo", frames=4))
    runner = CliRunner()
    out = tmp_path / "run"
    r = runner.invoke(app, ["track", str(clip), "--out", str(out), "-n", "10", "--layers", "1", "--no-recovery",
                            "--output-frame", "canonical", "--quiet"])
    assert r.exit_code == 0, r.output
    m = json.loads((out / "metrics.json").read_text())
    assert m["coordinates"]["frame"] == "canonical" and m["config"]["frame"] == "canonical"
    with np.load(out / "estimate.npz") as z:
        np.testing.assert_array_equal(z["to_canonical"], np.eye(4))  # a BVH clip: its frame is the tracker's
    r = runner.invoke(app, ["track", str(clip), "--out", str(tmp_path / "o2"), "--output-frame", "camera"])
    assert r.exit_code == 2 and "--output-frame" in r.output
