"""The commands on hostile options and files (issue 15): one error line, exit code 2, no partial output.

Every check here fires before any tracking, so the tests are fast: a run that
got as far as the filter would take seconds and leave files behind.
"""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
import pytest
from typer.testing import CliRunner

from artrack.cli import app
from artrack.tracking import resources

runner = CliRunner()


def _fails(args, *expect):
    r = runner.invoke(app, args)
    out = r.output
    assert r.exit_code == 2, out
    assert "Traceback" not in out and out.lstrip().startswith("error:"), out
    assert out.count("\n") <= 3, out  # one line (maybe wrapped)
    for e in expect:
        assert e in out, out
    return out


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    """The built-in motion as a BVH file (``artrack track`` takes a clip)."""
    from artrack import default_motion, write_bvh

    path = tmp_path_factory.mktemp("clip") / "builtin.bvh"
    write_bvh(path, default_motion())
    return str(path)


def _refused_by_the_parser(args, option):
    """A value out of an option's range: Typer's usage error naming the option, exit 2, before any work."""
    r = runner.invoke(app, args)
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output and option in r.output and "--help' for help" in r.output, r.output
    return r.output


def _npy(arr) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr)
    return buf.getvalue()


@pytest.mark.parametrize("opt, value", [("--sigma", "1e-300"), ("--sigma", "nan"), ("--sigma", "100"),
                                        ("--tau", "0"), ("--tau", "-1"), ("--tau", "inf")])
def test_track_refuses_unphysical_sigma_and_tau(tmp_path, opt, value):
    out = tmp_path / "run"
    _refused_by_the_parser(["track", "--frames", "3", opt, value, "--out", str(out), "-q"], opt)
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_track_refuses_a_run_that_does_not_fit_in_memory(tmp_path, clip):
    out = tmp_path / "run"
    msg = _fails(["track", clip, "--frames", "100000", "--particles", "100000", "--sim-points", "1000000",
                  "--out", str(out), "-q"], "memory", "--force", "100000 particles")
    assert "GiB" in msg or "TiB" in msg
    assert not out.exists()


def test_memory_check_numbers():
    need = resources.run_bytes(100_000_000, 1000, 3)
    assert need > 2.9 * 2 ** 40  # about 3 TiB for 10^8 particles (32 KiB each)
    with pytest.raises(resources.ArgumentError, match="needs about .* but this machine has 1.0 GiB"):
        resources.check_memory(need, "x", available=2 ** 30)
    resources.check_memory(need, "x", force=True, available=2 ** 30)
    assert resources.available_memory() is None or resources.available_memory() > 0


def test_track_refuses_a_non_run_out_folder_before_tracking(tmp_path, clip):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    _fails(["track", clip, "--frames", "3", "--out", str(out), "-q"], "not a run folder", str(out))
    assert (out / "thesis.tex").read_text() == "precious" and len(list(out.iterdir())) == 1


def test_track_refuses_an_unwritable_out_before_tracking(tmp_path, clip):
    _fails(["track", clip, "--frames", "3", "--out", "/proc/artrack-out", "-q"], "cannot write")
    f = tmp_path / "file"
    f.write_text("x")
    _fails(["track", clip, "--frames", "3", "--out", str(f / "run"), "-q"], "not a folder")


def test_track_finds_a_bad_frame_time_before_tracking(tmp_path):
    pts = tmp_path / "pts.npz"
    with zipfile.ZipFile(pts, "w") as zf:
        zf.writestr("points.npy", _npy(np.zeros((4, 3))))
        zf.writestr("counts.npy", _npy(np.array([2, 2])))
        zf.writestr("frame_time.npy", _npy(np.array([0.1, 0.2])))
    out = tmp_path / "run"
    _fails(["track", "--points", str(pts), "--init", "whatever.bvh", "--out", str(out), "-q"], "frame_time",
           str(pts))
    assert not out.exists()


def test_track_refuses_a_nan_camera(tmp_path):
    pts = tmp_path / "pts.npz"
    with zipfile.ZipFile(pts, "w") as zf:
        zf.writestr("points.npy", _npy(np.zeros((4, 3))))
        zf.writestr("counts.npy", _npy(np.array([2, 2])))
        zf.writestr("camera.npy", _npy(np.array(json.dumps({"position": [float("nan"), 1, 3]}))))
    out = tmp_path / "run"
    _fails(["track", "--points", str(pts), "--init", "whatever.bvh", "--out", str(out), "-q"], "finite", str(pts))
    assert not out.exists()


def test_track_on_a_truncated_points_file(tmp_path):
    pts = tmp_path / "pts.npz"
    buf = io.BytesIO()
    np.savez(buf, points=np.zeros((4, 3)), counts=np.array([2, 2]))
    pts.write_bytes(buf.getvalue()[:150])
    _fails(["track", "--points", str(pts), "--init", "x.bvh", "--out", str(tmp_path / "run"), "-q"], str(pts))


def test_simulate_output_must_be_npz_and_writable(tmp_path):
    _fails(["simulate", "nope.bvh", "--out", str(tmp_path / "x.dat")], ".npz")
    _fails(["simulate", "nope.bvh", "--out", "/proc/x.npz"], "cannot write")
    _refused_by_the_parser(["simulate", "nope.bvh", "--sim-points", "2000000000", "--out", str(tmp_path / "x.npz")],
                           "--sim-points")
    _fails(["simulate", "nope.bvh", "--sim-points", "1000000", "-t", "100000", "--out", str(tmp_path / "x.npz")],
           "memory", "--force")
    assert list(tmp_path.iterdir()) == []


def test_an_interrupted_save_npz_leaves_nothing(tmp_path, monkeypatch):
    from artrack.io import pointclouds

    def killed(fh, **arrays):
        fh.write(b"PK\x03\x04 half a file")
        raise KeyboardInterrupt

    monkeypatch.setattr(pointclouds.np, "savez_compressed", killed)
    with pytest.raises(KeyboardInterrupt):
        pointclouds.save_npz(tmp_path / "x.npz", [np.zeros((2, 3))])
    assert list(tmp_path.iterdir()) == []


def test_render_names_the_bad_files(tmp_path):
    d = tmp_path / "run"
    d.mkdir()
    (d / "estimate.npz").write_bytes(b"PK\x03\x04truncated")
    (d / "metrics.json").write_text("{}")
    _fails(["render", str(d), "--out", str(tmp_path / "v.gif"), "-q"], "estimate.npz")
    _fails(["render", str(tmp_path / "none"), "--out", str(tmp_path / "v.gif"), "-q"], "no such run folder")
    assert not (tmp_path / "v.gif").exists()


def test_sweep_refuses_orphan_runs_and_memory(tmp_path):
    out = tmp_path / "sw"
    (out / "runs").mkdir(parents=True)
    (out / "runs" / "default__angular__10__0.json").write_text("{}")
    _fails(["sweep", "default", "--out", str(out), "--particles", "10", "--trials", "1", "--frames", "3",
            "--workers", "1", "-q"], "--adopt", "no sweep.json")
    _fails(["sweep", "default", "--out", str(out), "--particles", "10", "--trials", "1", "--frames", "3",
            "--dry-run"], "--adopt")
    assert sorted(p.name for p in out.iterdir()) == ["runs"]
    out2 = tmp_path / "big"
    _fails(["sweep", "default", "--out", str(out2), "--particles", "100000", "--trials", "1", "--frames", "100000",
            "--sim-points", "1000000", "--workers", "2", "-q"], "memory", "2 workers")
    assert not out2.exists()
    _fails(["sweep", "default", "--out", str(out2), "--particles", "10", "--trials", "1", "--frames", "3",
            "--scheduler", "tcp://nohost", "-q"], "address like")


SWEEP = ["--particles", "10", "--trials", "1", "--frames", "3", "-q"]


def test_sweep_refuses_a_locked_folder(tmp_path):
    from artrack.experiments.sweep.guard import SweepLock

    out = tmp_path / "sw"
    with SweepLock(out):
        _fails(["sweep", "default", "--out", str(out), "--workers", "1", *SWEEP], "in use by another sweep")


def test_sweep_on_a_silent_scheduler_fails_in_seconds(tmp_path):
    import socket
    import time

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)  # accepts (the kernel completes the handshake) and never answers
    try:
        t = time.monotonic()
        _fails(["sweep", "default", "--out", str(tmp_path / "sw"), "--scheduler",
                f"tcp://127.0.0.1:{srv.getsockname()[1]}", "--scheduler-timeout", "1", *SWEEP], "no Dask handshake")
        assert time.monotonic() - t < 30
    finally:
        srv.close()
    assert not (tmp_path / "sw" / ".sweep.lock").exists()
