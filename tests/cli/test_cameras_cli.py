"""``--cameras auto|N`` of ``artrack track`` and ``artrack simulate``: how many simulated cameras stand where."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from artrack.bench.data import shared_data_dir
from artrack.cli import app

runner = CliRunner()


def _walk():
    d = shared_data_dir()
    path = None if d is None else d / "bandai" / "walk_normal_001.bvh"
    if path is None or not path.is_file():
        pytest.skip("shared data folder absent")
    return str(path)


@pytest.mark.parametrize("command", ["track", "simulate"])
@pytest.mark.parametrize("bad", ["0", "-1", "x", "9", "2.5", ""])
def test_a_bad_camera_count_exits_2_naming_the_option(command, bad, tmp_path):
    out = tmp_path / ("run" if command == "track" else "p.npz")
    r = runner.invoke(app, [command, str(tmp_path / "any.bvh"), "--cameras", bad, "--out", str(out)])
    assert r.exit_code == 2, r.output
    assert "--cameras" in r.output
    assert not out.exists()


def test_cameras_are_refused_with_recorded_points(tmp_path):
    pts = tmp_path / "p.npy"
    np.save(pts, np.zeros((10, 3)))
    r = runner.invoke(app, ["track", "--points", str(pts), "--cameras", "2", "--out", str(tmp_path / "run")])
    assert r.exit_code == 2, r.output
    assert "--cameras" in r.output and "--points" in r.output


def test_track_reports_the_cameras_in_metrics_and_the_summary(tmp_path):
    out = tmp_path / "run"
    r = runner.invoke(app, ["track", _walk(), "-t", "30", "-n", "100", "--out", str(out)])
    assert r.exit_code == 0, r.output
    m = json.loads((out / "metrics.json").read_text())
    where = m["camera_placement"]
    assert where["n_cameras"] == len(where["cameras"]) >= 1 and where["sensor_range_m"] == 4.5
    assert where["max_distance_m"] <= 4.5 and where["uncovered_frames"] == []
    for cam in where["cameras"]:
        assert len(cam["position"]) == 3 and len(cam["target"]) == 3 and cam["max_distance_m"] <= 4.5
    assert m["skin"] == ("half" if where["n_cameras"] == 1 else "full")
    text = " ".join(r.output.split())
    assert f"camera 1 of {where['n_cameras']}" in text and "m from the subject" in text


def test_simulate_with_two_cameras_writes_fused_clouds_without_a_camera(tmp_path):
    from artrack.io import load_point_clouds

    out = tmp_path / "p.npz"
    r = runner.invoke(app, ["simulate", _walk(), "-t", "3", "--sim-points", "200", "--cameras", "2",
                            "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "camera 1 of 2 at (" in r.output and "camera 2 of 2 at (" in r.output
    s = load_point_clouds(out)
    assert s.counts.tolist() == [200, 200, 200] and s.camera is None and s.camera_centre is None
    assert s.meta["camera_placement"]["n_cameras"] == 2 and len(s.meta["cameras"]) == 2


def test_simulate_with_one_camera_is_as_before(tmp_path):
    from artrack.io import load_point_clouds

    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    for out, extra in ((a, []), (b, ["--cameras", "1"])):
        r = runner.invoke(app, ["simulate", _walk(), "-t", "2", "--sim-points", "100", "--out", str(out), *extra])
        assert r.exit_code == 0, r.output
        assert "camera 1 of 1 at (" in r.output
    sa, sb = load_point_clouds(a), load_point_clouds(b)
    assert sa.camera == sb.camera and sa.camera is not None
    for x, y in zip(sa.frames, sb.frames):
        np.testing.assert_array_equal(x, y)
