import pytest
from typer.testing import CliRunner

from artrack.bench.data import shared_data_dir
from artrack.cli import app

runner = CliRunner()


def _clip():
    d = shared_data_dir()
    if d is None:
        pytest.skip("shared data folder absent")
    return str(d / "bandai" / "wave-both-hands_normal_001.bvh")


def test_simulate_writes_a_sequence(tmp_path):
    from artrack.io import load_point_clouds
    out = tmp_path / "p.npz"
    r = runner.invoke(app, ["simulate", _clip(), "--frames", "2", "--sim-points", "200", "--sensor-seed", "3",
                            "--out", str(out)])
    assert r.exit_code == 0, r.output
    s = load_point_clouds(out)
    assert s.counts.tolist() == [200, 200] and s.truth.shape == (2, 16, 3) and s.camera is not None
    out2 = tmp_path / "q.npz"
    runner.invoke(app, ["simulate", _clip(), "-t", "2", "--sim-points", "200", "--sensor-seed", "3", "-o", str(out2)])
    assert (load_point_clouds(out2)[1] == s[1]).all()


def test_show_frame_and_errors(tmp_path):
    out = tmp_path / "f.png"
    r = runner.invoke(app, ["show-frame", _clip(), "--frame", "50", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert out.stat().st_size > 10000
    r = runner.invoke(app, ["show-frame", _clip(), "--frame", "5000", "--out", str(out)])
    assert r.exit_code == 2 and "--frame" in r.output
    r = runner.invoke(app, ["show-frame", _clip(), "--sim-points", "0", "--out", str(out)])
    assert r.exit_code == 2 and "--sim-points" in r.output
    r = runner.invoke(app, ["simulate", str(tmp_path / "nope.bvh"), "--out", str(tmp_path / "x.npz")])
    assert r.exit_code == 2 and "nope.bvh" in r.output
