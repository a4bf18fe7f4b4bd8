"""Run folders written whole (issue 15): staged in a hidden sibling, renamed into place; readers name the file."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from artrack.errors import RunDirError
from artrack.io import rundir
from artrack.io._rundir_atomic import MARKER, check_out_dir, is_run_dir, staged_dir


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A tiny real run: the built-in motion, 3 frames, 8 particles, 60 points."""
    from artrack.tracking.config import TrackConfig
    from artrack.tracking.clip import prepare_clip
    from artrack.tracking.run import run_tracking

    clip = prepare_clip(None, 3, points=60)
    return clip, run_tracking(clip, TrackConfig.paper(prior="angular", particles=8), 0)


def _siblings(out):
    return sorted(p.name for p in out.parent.iterdir() if p.name != out.name)


def test_save_run_writes_a_marked_folder_and_nothing_beside_it(tmp_path, run):
    clip, res = run
    out = tmp_path / "run"
    rundir.save_run(out, res, clip)
    assert (out / MARKER).is_file() and is_run_dir(out)
    assert {"metrics.json", "estimate.npz", "estimate.bvh"} <= {p.name for p in out.iterdir()}
    assert json.loads((out / MARKER).read_text())["files"] == sorted(p.name for p in out.iterdir()
                                                                     if p.name != MARKER)
    assert _siblings(out) == []
    back = rundir.load_run(out)
    np.testing.assert_allclose(back.theta, res.theta)


def test_a_previous_run_is_replaced_whole(tmp_path, run):
    clip, res = run
    out = tmp_path / "run"
    rundir.save_run(out, res, clip, extras={"old.txt": lambda p: p.write_text("old")})
    rundir.save_run(out, res, clip)
    assert not (out / "old.txt").exists() and is_run_dir(out)
    assert _siblings(out) == []


def test_a_legacy_run_folder_without_marker_is_replaced(tmp_path, run):
    clip, res = run
    out = tmp_path / "legacy"
    out.mkdir()
    for name in ("metrics.json", "estimate.npz", "error.png"):
        (out / name).write_text("x")
    rundir.save_run(out, res, clip)
    assert (out / MARKER).is_file()


@pytest.mark.parametrize("content", [{"precious.txt": "keep me"}, {"metrics.json": "{}", "estimate.npz": "",
                                                                    "notes.md": "mine"}])
def test_a_folder_that_is_not_a_run_is_refused_untouched(tmp_path, run, content):
    clip, res = run
    out = tmp_path / "home"
    out.mkdir()
    for k, v in content.items():
        (out / k).write_text(v)
    with pytest.raises(RunDirError, match="not a run folder") as info:
        rundir.save_run(out, res, clip)
    assert str(out) in str(info.value)
    assert {p.name: p.read_text() for p in out.iterdir()} == content
    assert _siblings(out) == []


def test_a_file_or_an_unwritable_place_is_refused(tmp_path):
    f = tmp_path / "file.txt"
    f.write_text("x")
    with pytest.raises(RunDirError, match="not a folder"):
        check_out_dir(f)
    with pytest.raises(RunDirError, match="not a folder"):
        check_out_dir(f / "sub")
    with pytest.raises(RunDirError, match="cannot write"):
        check_out_dir("/proc/artrack-run")  # read-only even for root


@pytest.mark.parametrize("stop", [KeyboardInterrupt, RuntimeError])
def test_an_interruption_leaves_the_old_run_or_nothing(tmp_path, run, stop):
    clip, res = run

    def interrupted(path):
        path.write_text("half")
        raise stop("killed while writing")

    new = tmp_path / "new"
    with pytest.raises(stop):
        rundir.save_run(new, res, clip, extras={"error.png": interrupted})
    assert not new.exists() and _siblings(new) == []
    old = tmp_path / "old"
    rundir.save_run(old, res, clip)
    before = {p.name: p.read_bytes() for p in old.iterdir()}
    with pytest.raises(stop):
        rundir.save_run(old, res, clip, extras={"error.png": interrupted})
    assert {p.name: p.read_bytes() for p in old.iterdir()} == before
    assert [n for n in _siblings(old) if n.startswith(".")] == []


def test_staging_folders_of_dead_processes_are_removed(tmp_path):
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    out = tmp_path / "run"
    left = tmp_path / f".run.partial-{p.pid}-deadbeef"
    left.mkdir()
    (left / "metrics.json").write_text("{}")
    mine = tmp_path / f".run.partial-{os.getpid()}-cafe0001"  # this process still runs: kept
    mine.mkdir()
    with staged_dir(out) as stage:
        (stage / "a.txt").write_text("a")
    assert not left.exists() and mine.exists()
    assert (out / "a.txt").read_text() == "a"


# --------------------------------------------------------------------------- readers
def test_load_run_names_the_broken_file(tmp_path, run):
    clip, res = run
    out = tmp_path / "run"
    rundir.save_run(out, res, clip)
    npz = out / "estimate.npz"
    good = npz.read_bytes()
    npz.write_bytes(good[: len(good) // 2])
    with pytest.raises(RunDirError, match="estimate.npz"):
        rundir.load_run(out)
    npz.write_bytes(good)
    mj = out / "metrics.json"
    for bad in ('{"clip": ', "[1, 2]", "\xff\xfe"):
        mj.write_text(bad, encoding="latin-1")
        with pytest.raises(RunDirError, match="metrics.json"):
            rundir.load_run(out)
    with pytest.raises(RunDirError, match="no such run folder"):
        rundir.load_run(tmp_path / "nope")


def test_load_run_checks_shapes(tmp_path, run):
    clip, res = run
    out = tmp_path / "run"
    rundir.save_run(out, res, clip)
    with np.load(out / "estimate.npz") as z:
        data = dict(z)
    for key, value, what in (("end_effectors", np.array([0, 999]), "outside"), ("theta", np.zeros((2,)), "theta"),
                             ("positions", np.full_like(data["positions"], np.nan), "non-finite"),
                             ("camera_centre", np.zeros(4), "camera_centre")):
        np.savez(out / "estimate.npz", **{**data, key: value})
        with pytest.raises(RunDirError, match=what):
            rundir.load_run(out)


def test_render_on_a_truncated_run_prints_one_line(tmp_path, run):
    """Through a real process: stderr holds the error line, no traceback, and no video is left."""
    clip, res = run
    out = tmp_path / "run"
    rundir.save_run(out, res, clip)
    raw = (out / "estimate.npz").read_bytes()
    (out / "estimate.npz").write_bytes(raw[:100])
    video = tmp_path / "v.gif"
    r = subprocess.run([sys.executable, "-m", "artrack", "render", str(out), "--out", str(video)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert "estimate.npz" in r.stderr and "Traceback" not in r.stderr + r.stdout
    assert not video.exists() and [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_a_killed_writer_leaves_the_old_run_and_its_leftovers_are_cleaned(tmp_path, run):
    """SIGKILL while the run folder is being written: the old folder stays whole; the next save removes the rest."""
    import signal
    import time

    clip, res = run
    out = tmp_path / "run"
    rundir.save_run(out, res, clip)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    code = ("import sys, time, pickle; from artrack.io import rundir; clip, res = pickle.load(open(sys.argv[1], 'rb'));"
            "rundir.save_run(sys.argv[2], res, clip, extras={'slow.png': lambda p: (print('writing', flush=True),"
            " p.write_text('half'), time.sleep(60))})")
    import pickle

    blob = tmp_path / "run.pkl"
    blob.write_bytes(pickle.dumps((clip, res)))
    p = subprocess.Popen([sys.executable, "-c", code, str(blob), str(out)], stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "writing"
        time.sleep(0.2)
    finally:
        p.send_signal(signal.SIGKILL)
        p.wait()
    assert {q.name: q.read_bytes() for q in out.iterdir()} == before
    assert any(n.startswith(".run.partial-") for n in _siblings(out))  # what the killed process left
    rundir.save_run(out, res, clip)
    assert [n for n in _siblings(out) if n.startswith(".")] == []
