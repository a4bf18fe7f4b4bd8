"""The tracker end to end on real motion capture: accuracy, determinism, the commands."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from artrack import Tracker, forward_kinematics, read_bvh
from artrack.cli import app
from artrack.tracking.config import TrackConfig
from artrack.tracking.prior_source import learn_prior
from artrack.tracking.run import make_likelihood, run_tracking
from artrack.tracking.clip import prepare_clip

runner = CliRunner()


@pytest.fixture(scope="module")
def wave_clip(wave_path):
    return prepare_clip(wave_path)


@pytest.fixture(scope="module")
def short_clip(wave_path):
    return prepare_clip(wave_path, 30, points=500)


def test_projected_prior_follows_the_wave_clip(wave_clip):
    result = run_tracking(wave_clip, TrackConfig.paper(prior="projected", particles=500), seed=0)
    m = result.metrics
    assert m["frames"] == 201 and m["tracked_frames"] == 200
    assert m["error_m"] < 0.10, m
    assert m["max_frame_error_m"] < 0.25, m
    assert m["fit_residual_m"] < 0.005
    assert result.theta.shape == (201, 28) and result.positions.shape == (201, 16, 3)
    np.testing.assert_allclose(result.positions[0], forward_kinematics(wave_clip.model, wave_clip.theta[0]))


def test_more_particles_do_not_increase_the_error(short_clip):
    def mean_error(n):
        return np.mean([run_tracking(short_clip, TrackConfig.paper(prior="angular", particles=n), seed=s).metrics["error_m"]
                        for s in range(3)])

    few, many = mean_error(20), mean_error(300)
    assert many <= few, (few, many)


def test_same_seed_bit_identical_and_seed_matters(short_clip):
    cfg = TrackConfig.paper(prior="tangent", particles=100)
    a = run_tracking(short_clip, cfg, seed=4)
    b = run_tracking(short_clip, cfg, seed=4)
    c = run_tracking(short_clip, cfg, seed=5)
    np.testing.assert_array_equal(a.theta, b.theta)
    assert not np.array_equal(a.theta, c.theta)


def test_streaming_api_equals_track_command(tmp_path, wave_path):
    out = tmp_path / "run"
    r = runner.invoke(app, ["track", str(wave_path), "--prior", "projected", "--particles", "64", "--frames", "12",
                            "--sim-points", "400", "--seed", "3", "--out", str(out), "--quiet", "--learn-from-clip"])
    assert r.exit_code == 0, r.output
    saved = np.load(out / "estimate.npz")
    # the same run by hand, one frame at a time (with the command's default annealed layers and recovery)
    from artrack.tracking.config import USER_LAYERS, USER_RECOVERY
    from artrack.filter.recovery import BodyPartRecovery

    clip = prepare_clip(wave_path, 12, points=400)
    lik = make_likelihood(clip)
    assert USER_RECOVERY
    tracker = Tracker(clip.model, learn_prior("projected", clip), lik, 64,
                      np.random.default_rng(np.random.SeedSequence(3)), clip.theta[0], layers=USER_LAYERS,
                      recovery=BodyPartRecovery(clip.model, lik, frame_time=clip.frame_time))
    thetas = [clip.theta[0]] + [tracker.step(p).theta for p in clip.points[1:]]
    np.testing.assert_array_equal(np.array(thetas), saved["theta"])
    # every output is there and consistent
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("prior", "particles", "frames", "error_m", "smoothness_m", "seconds_per_frame", "fps", "mean_ess"):
        assert key in metrics
    assert metrics["frames"] == 12 and metrics["particles"] == 64
    assert (out / "error.png").stat().st_size > 10_000
    bvh = read_bvh(out / "estimate.bvh")
    np.testing.assert_allclose(bvh.positions()[:, [bvh.skeleton.index(n) for n in ("pelvis", "l_elbow")]],
                               saved["positions"][:, [clip.model.index(n) for n in ("pelvis", "l_elbow")]], atol=1e-6)
    # and it renders
    gif = tmp_path / "video.gif"
    r = runner.invoke(app, ["render", str(out), "--out", str(gif), "--every", "4", "--quiet"])
    assert r.exit_code == 0, r.output
    import imageio.v2 as imageio
    frames = imageio.mimread(gif)
    assert len(frames) == 3 and frames[0].shape[2] in (3, 4)


def test_track_recorded_point_clouds(tmp_path, wave_path):
    pts = tmp_path / "points.npz"
    r = runner.invoke(app, ["simulate", str(wave_path), "--frames", "8", "--sim-points", "300", "--out", str(pts)])
    assert r.exit_code == 0, r.output
    out = tmp_path / "rec"
    r = runner.invoke(app, ["track", "--points", str(pts), "--init", str(wave_path), "--prior", "angular",
                            "--particles", "50", "--out", str(out), "--quiet"])
    assert r.exit_code == 0, r.output
    m = json.loads((out / "metrics.json").read_text())
    assert m["frames"] == 8
    assert m["error_m"] is not None and m["error_m"] < 0.15  # the .npz carries the recorded joints


def test_track_errors_are_clean(tmp_path, wave_path):
    r = runner.invoke(app, ["track", str(wave_path), "--prior", "gaussian", "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "--prior" in r.output and "gaussian" in r.output
    r = runner.invoke(app, ["track", "--points", str(tmp_path / "none.npz"), "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "none.npz: no such file or directory" in r.output  # no --init: the stranger path
    r = runner.invoke(app, ["track", str(tmp_path / "missing.bvh"), "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "cannot read file" in r.output
    r = runner.invoke(app, ["track", str(wave_path), "--scale", "l_ankle", "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "NAME=FACTOR" in r.output
    r = runner.invoke(app, ["render", str(tmp_path), "--out", str(tmp_path / "v.avi")])
    assert r.exit_code == 2


def test_scale_factors_reach_the_prior(short_clip):
    base = learn_prior("projected", short_clip)
    feet = learn_prior("projected", short_clip, scale={"l_ankle": 0.1, "r_ankle": 0.1})
    i = short_clip.model.end_effector_names.index("l_ankle")
    np.testing.assert_allclose(feet.variances[3 * i:3 * i + 3], np.maximum(base.variances[3 * i:3 * i + 3] * 0.01, 1e-8))


def test_demo_runs_on_the_builtin_motion(tmp_path):
    r = runner.invoke(app, ["demo", "--out", str(tmp_path), "--particles", "40", "--frames", "10", "--quiet"])
    assert r.exit_code == 0, r.output
    for prior in ("angular", "projected", "tangent"):
        assert prior in r.output
        assert (tmp_path / prior / "metrics.json").is_file()
    assert (tmp_path / "errors.png").stat().st_size > 10_000


def test_covariance_command_grows_along_chains(wave_path):
    r = runner.invoke(app, ["covariance", str(wave_path), "--json"])
    assert r.exit_code == 0, r.output
    report = json.loads(r.output)
    arm = [item["std_m"] for item in report["chains"]["left_arm"]]
    assert [i["name"] for i in report["chains"]["left_arm"]] == ["pelvis", "l_shoulder", "l_elbow", "l_wrist"]
    assert arm == sorted(arm) and arm[-1] > 2 * arm[1]
    # arms raised (frame 60 of the built-in motion): the hands are the farthest from the pelvis
    r = runner.invoke(app, ["covariance", "--isotropic", "2", "--frame", "60", "--json"])
    assert r.exit_code == 0
    iso = json.loads(r.output)["chains"]["right_arm"]
    assert iso[0]["std_m"] == 0.0 and iso[-1]["std_m"] > iso[-2]["std_m"] > iso[1]["std_m"]
    r = runner.invoke(app, ["covariance", "--isotropic", "-1"])
    assert r.exit_code == 2


def test_prepare_clip_frame_range_and_errors():
    from artrack import default_motion
    clip = prepare_clip(None, 5, start=10, simulate=False)
    np.testing.assert_array_equal(clip.theta, default_motion().theta[10:15])
    assert clip.n_frames == 5 and clip.points == [] and clip.fit_residual_m == 0.0
    with pytest.raises(ValueError, match="at least 2"):
        prepare_clip(None, 1)
    with pytest.raises(ValueError, match="outside the clip"):
        prepare_clip(None, 5, start=500)
    with pytest.raises(ValueError, match="prior must be one of"):
        TrackConfig.paper(prior="gaussian")
    with pytest.raises(ValueError, match="particles"):
        TrackConfig.paper(particles=0)
    with pytest.raises(ValueError, match="sigma must be a positive"):
        TrackConfig.paper(sigma=-1.0)
    with pytest.raises(ValueError, match="solver must be one of"):
        TrackConfig.paper(solver="magic")
    with pytest.raises(TypeError, match="Clip"):
        run_tracking("clip.bvh")


def test_fit_from_another_clip(tmp_path, wave_path, data_dir):
    other = data_dir / "bandai" / "punch_normal_001.bvh"
    for prior in ("angular", "tangent"):
        out = tmp_path / prior
        r = runner.invoke(app, ["track", str(wave_path), "--prior", prior, "--particles", "30", "--frames", "5",
                                "--sim-points", "200", "--fit-from", str(other), "--out", str(out), "--quiet"])
        assert r.exit_code == 0, r.output
        assert json.loads((out / "metrics.json").read_text())["frames"] == 5
    # the variances really come from the other clip
    wave = prepare_clip(wave_path, 5, simulate=False)
    punch = prepare_clip(other, simulate=False)
    own, learned = learn_prior("tangent", wave), learn_prior("tangent", wave, learn_from=punch)
    assert not np.allclose(own.variances, learned.variances)
    np.testing.assert_allclose(learned.variances, learn_prior("tangent", punch).variances)
