"""One pipeline: the Python API and the command line run the same configuration and give the same estimate."""

import json
from dataclasses import asdict

import numpy as np
import pytest
from typer.testing import CliRunner

import artrack
from artrack.cli.app import app
from artrack.errors import ArgumentError
from artrack.io.pointclouds import save_npz
from artrack.tracking.config import USER_LAYERS, USER_RECOVERY, TrackConfig
from artrack.tracking.prior_source import resolve_prior_source

from ..conftest import needs_data

runner = CliRunner()


def test_the_default_is_artrack_tracks_and_the_paper_preset_is_the_papers_filter():
    d, p = TrackConfig(), TrackConfig.paper()
    assert d == TrackConfig.default()
    assert (d.layers, d.recovery, d.library) == (USER_LAYERS, USER_RECOVERY, "default")
    assert (p.layers, p.recovery, p.library) == (1, False, "clip") and p.is_paper and not d.is_paper
    assert TrackConfig.paper(particles=7).particles == 7
    with pytest.raises(ArgumentError, match="dynamics"):
        TrackConfig(dynamics="sideways")
    with pytest.raises(ArgumentError, match="per_limb"):
        TrackConfig.paper(per_limb=True)


def test_the_prior_source_is_resolved_in_one_place():
    from artrack.priors.library.per_limb import PerLimbLibrary
    from artrack.priors.library.pooled import PriorLibrary
    from artrack.priors.library.regimes import RegimeLibrary

    learn, lib, dyn = resolve_prior_source(TrackConfig())
    assert learn is None and isinstance(lib, RegimeLibrary) and dyn is None  # each regime's own dynamics
    learn, lib, dyn = resolve_prior_source(TrackConfig(per_limb=False))
    assert isinstance(lib, PriorLibrary) and dyn == "constant-velocity"
    learn, lib, dyn = resolve_prior_source(TrackConfig(per_limb=True, dynamics="random-walk"))
    assert isinstance(lib, PerLimbLibrary) and dyn == "random-walk"
    assert resolve_prior_source(TrackConfig.paper()) == (None, None, "random-walk")  # the tracked clip
    marker = object()
    assert resolve_prior_source(TrackConfig.paper(), clip=marker) == (marker, None, "random-walk")


@needs_data
def test_track_clip_equals_artrack_track(data_dir, tmp_path):
    clip = data_dir / "bandai" / "wave-both-hands_normal_001.bvh"
    res = artrack.track_clip(clip, frames=5, config=TrackConfig(particles=40), seed=3)
    out = tmp_path / "run"
    r = runner.invoke(app, ["track", str(clip), "-t", "5", "-n", "40", "--seed", "3", "-q", "--out", str(out)])
    assert r.exit_code == 0, r.output
    m = json.loads((out / "metrics.json").read_text())
    assert m["config"] == json.loads(json.dumps(asdict(res.config)))
    assert m["prior_source"] == res.metrics["prior_source"] and m["error_m"] == res.metrics["error_m"]
    with np.load(out / "estimate.npz") as z:
        np.testing.assert_array_equal(z["theta"], res.theta)


@needs_data
def test_track_points_equals_artrack_track_points(data_dir, tmp_path):
    from artrack.experiments.strangers import simulate_stranger

    s = simulate_stranger(data_dir / "bandai" / "wave-both-hands_normal_001.bvh", turn_deg=30, frames=3,
                          cameras=3)
    f = tmp_path / "fused.npz"
    save_npz(f, s["clouds"])
    res, _, _ = artrack.track_points(s["clouds"], config=TrackConfig(particles=30), seed=1, name="fused",
                                     source=str(f))
    out = tmp_path / "run"
    r = runner.invoke(app, ["track", "--points", str(f), "-n", "30", "--seed", "1", "-q", "--out", str(out)])
    assert r.exit_code == 0, r.output
    m = json.loads((out / "metrics.json").read_text())
    assert m["config"] == json.loads(json.dumps(asdict(res.config)))
    assert m["prior_source"] == res.metrics["prior_source"]
    with np.load(out / "estimate.npz") as z:
        np.testing.assert_array_equal(z["theta"], res.theta)


def test_bad_values_name_the_option_on_every_input_path(tmp_path):
    for args in (["x.bvh", "--skin", "weird"], ["x.bvh", "--up", "q"], ["--points", "p.npz", "--rays", "x"],
                 ["x.bvh", "--seed", "-1"], ["x.bvh", "--layers", "2000"]):
        r = runner.invoke(app, ["track", *args, "--out", str(tmp_path / "o")])
        assert r.exit_code == 2, (args, r.output)
        assert args[-2] in r.output, (args, r.output)
    r = runner.invoke(app, ["track", "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "--points" in r.output and "demo" in r.output


@needs_data
def test_a_bvh_clip_refuses_the_clouds_only_options(data_dir, tmp_path):
    clip = str(data_dir / "bandai" / "bow_normal_001.bvh")
    r = runner.invoke(app, ["track", clip, "--skin", "full", "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "--skin is for --points" in r.output


def test_a_stream_tracks_one_frame_at_a_time_in_the_input_frame():
    from artrack.experiments.strangers import simulate_stranger

    s = simulate_stranger(None, turn_deg=20, frames=4, cameras=3)
    R = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # the clouds in a Z-up frame
    clouds = [c @ R.T for c in s["clouds"]]
    stream = artrack.PointStream(clouds[:2], config=TrackConfig(particles=30), seed=0)
    est = stream.push(clouds[2])
    assert est.positions.shape == (stream.model.n_joints, 3) and stream.frames == 1
    # back in the canonical frame the estimate is the tracker's own
    np.testing.assert_allclose(est.positions @ stream.rotation.T,
                               artrack.forward_kinematics(stream.model, est.theta), atol=1e-9)
    with pytest.raises(ArgumentError, match="shape"):
        stream.push(np.zeros((4, 2)))
