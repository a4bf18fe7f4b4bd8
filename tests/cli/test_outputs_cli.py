"""Every command that writes, on the output rule (issue 34): never an input, a special file or a user's file; a
user's file beside a run is never deleted; re-running onto artrack's own output works.

Each refusal is exit code 2 with one line naming the path, before any work, and leaves every file as it was
(its sha256). The FIFO cases run the command in a subprocess with a timeout: opening a pipe would block.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from artrack.cli import app

runner = CliRunner()
TINY = ["--frames", "3", "--particles", "20", "--sim-points", "100", "-q"]
SWEEP = ["--particles", "10", "--trials", "1", "--frames", "3", "--sim-points", "100", "--prior", "angular",
         "--workers", "1", "-q"]


def _sha(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _ok(args):
    r = runner.invoke(app, [str(a) for a in args])
    assert r.exit_code == 0, r.output
    return r


def _refused(args, *expect):
    r = runner.invoke(app, [str(a) for a in args])
    assert r.exit_code == 2, r.output
    assert r.output.lstrip().startswith("error:") and "Traceback" not in r.output, r.output
    for e in expect:
        assert str(e) in r.output, r.output
    return r.output


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """The built-in motion as a BVH, a tiny run folder, a library learned from the clip."""
    from artrack import default_motion, write_bvh

    d = tmp_path_factory.mktemp("inputs")
    clip = d / "clip.bvh"
    write_bvh(clip, default_motion())
    run = d / "run"
    _ok(["track", clip, *TINY, "--out", run])
    lib = d / "lib.json"
    _ok(["learn", clip, "--no-calibrate", "-q", "--out", lib])
    return {"clip": clip, "run": run, "lib": lib, "dir": d}


def _checksums(folder) -> dict:
    return {p: _sha(p) for p in Path(folder).rglob("*") if p.is_file()}


# --------------------------------------------------------------------------- --out = an input
def test_file_outputs_refuse_their_inputs(files, tmp_path):
    clip, run = files["clip"], files["run"]
    before = _checksums(files["dir"])
    link_npz = tmp_path / "clip.npz"
    os.link(clip, link_npz)  # the clip under another name: the same file
    link_gif = tmp_path / "metrics.gif"
    os.link(run / "metrics.json", link_gif)
    cases = [
        (["view", run, "--out", run / "estimate.npz"], "never writes over its input"),
        (["view", run, "--out", run / "metrics.json"], "never writes over its input"),
        (["render", run, "--out", link_gif, "-q"], "never writes over its input"),
        (["learn", clip, "--out", clip, "-q"], f"is the clip {clip}"),
        (["learn", f"{clip}@1", "--out", clip, "-q"], f"is the clip {clip}"),
        (["learn", "--evaluate", "loo", clip, clip, "--out", clip, "-q"], "is the clip"),
        (["simulate", clip, "--out", link_npz], "is the clip"),
        (["show-frame", clip, "--out", clip], "is the clip"),
        (["samples", clip, "--out", clip], "is the clip"),
        (["samples", clip, "--out", tmp_path / "s.png", "--json-out", clip], "--json-out", "is the clip"),
        (["samples", "--out", tmp_path / "s.png", "--json-out", tmp_path / "s.png"], "same file"),
    ]
    for args, *expect in cases:
        _refused(args, *expect)
    assert _checksums(files["dir"]) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.npz", "metrics.gif"]


def test_folder_outputs_refuse_their_inputs(files, tmp_path):
    clip, run, lib = files["clip"], files["run"], files["lib"]
    before = _checksums(files["dir"])
    _refused(["track", run / "estimate.bvh", *TINY, "--out", run], "never writes over its input")
    _refused(["track", clip, *TINY, "--library", run / "metrics.json", "--out", run], "never writes over its input")
    _refused(["track", clip, *TINY, "--out", clip], "not a folder")
    _refused(["track", clip, *TINY, "--library", lib, "--out", lib], "not a folder")
    _refused(["demo", clip, "--frames", "3", "--particles", "20", "-q", "--out", clip], "not a folder")
    _refused(["sweep", clip, *SWEEP, "--out", clip], "not a folder")
    _refused(["sweep", clip, *SWEEP, "--dry-run", "--out", clip], "not a folder")
    _refused(["study", "default", "--train", clip, "--out", clip, "-q"], "not a folder")
    assert _checksums(files["dir"]) == before


# --------------------------------------------------------------------------- --out = a FIFO
def _fifo_cases(d: Path, clip: Path, run: Path) -> list:
    out = {s: d / f"pipe{s}" for s in ("", ".html", ".gif", ".npz", ".png", ".json")}
    for p in out.values():
        os.mkfifo(p)
    return [
        ["view", run, "--out", out[".html"]],
        ["render", run, "--out", out[".gif"], "-q"],
        ["simulate", clip, "--out", out[".npz"]],
        ["show-frame", clip, "--out", out[".png"]],
        ["samples", "--out", out[".png"]],
        ["samples", "--out", d / "fine.png", "--json-out", out[".json"]],
        ["learn", clip, "--out", out[".json"], "-q"],
        ["learn", "--evaluate", "loo", clip, clip, "--out", out[".json"], "-q"],
        ["track", clip, *TINY, "--out", out[""]],
        ["demo", "--frames", "3", "--out", out[""], "-q"],
        ["sweep", "default", *SWEEP, "--out", out[""]],
        ["sweep", "default", *SWEEP, "--dry-run", "--out", out[""]],
        ["study", "default", "--train", clip, "--out", out[""], "-q"],
    ], out


def test_a_fifo_is_refused_within_seconds_and_stays_a_fifo(files, tmp_path):
    cases, pipes = _fifo_cases(tmp_path, files["clip"], files["run"])
    procs = [subprocess.Popen([sys.executable, "-m", "artrack", *map(str, args)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for args in cases]
    try:
        for args, p in zip(cases, procs):
            out, err = p.communicate(timeout=120)  # a command that opened the pipe would hang here
            assert p.returncode == 2, (args, out, err)
            assert err.startswith("error:") and ("FIFO" in err or "pipe" in err), (args, err)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    assert all(p.is_fifo() for p in pipes.values())
    assert not (tmp_path / "fine.png").exists()


def test_a_device_is_refused_and_left_a_device(files):
    import stat

    for args in (["view", files["run"], "--out", "/dev/null"], ["samples", "--json-out", "/dev/null", "--out",
                                                                 files["dir"] / "never.png"]):
        p = subprocess.run([sys.executable, "-m", "artrack", *map(str, args)], capture_output=True, text=True,
                           timeout=120)
        assert p.returncode == 2 and "/dev/null is a character device" in p.stderr, p.stderr
        assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    assert not (files["dir"] / "never.png").exists()


# --------------------------------------------------------------------------- --out = a user's file or folder
def test_a_users_file_is_refused_unchanged(files, tmp_path):
    clip, run = files["clip"], files["run"]
    notes = {s: tmp_path / f"notes{s}" for s in (".txt", ".html", ".gif", ".npz", ".png", ".json", ".pdf")}
    for p in notes.values():
        p.write_text("my notes, not artrack's")
    before = _checksums(tmp_path)
    for args in (["view", run, "--out", notes[".html"]], ["view", run, "--out", notes[".txt"]],
                 ["render", run, "--out", notes[".gif"], "-q"], ["simulate", clip, "--out", notes[".npz"]],
                 ["show-frame", clip, "--out", notes[".png"]], ["samples", "--out", notes[".pdf"]],
                 ["samples", "--out", tmp_path / "new.png", "--json-out", notes[".json"]],
                 ["learn", clip, "--out", notes[".json"], "-q"]):
        _refused(args, "exists and was not written by artrack; choose another")
    assert _checksums(tmp_path) == before


def test_a_users_folder_is_refused_unchanged(files, tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "report.md").write_text("# my report")
    (mine / "config.toml").write_text("mine = true")
    before = _checksums(mine)
    clip = files["clip"]
    _refused(["sweep", "default", *SWEEP, "--dry-run", "--out", mine], "folder artrack did not make", mine)
    _refused(["sweep", "default", *SWEEP, "--out", mine], "folder artrack did not make", mine)
    _refused(["study", "default", "--train", clip, "--out", mine, "-q"], "folder artrack did not make", mine)
    _refused(["demo", "--frames", "3", "--out", mine, "-q"], "folder artrack did not make", mine)
    _refused(["track", clip, *TINY, "--out", mine], "not a run folder", mine)
    assert _checksums(mine) == before and sorted(p.name for p in mine.iterdir()) == ["config.toml", "report.md"]


def test_a_users_file_beside_a_run_is_never_deleted(files, tmp_path):
    clip = files["clip"]
    run = tmp_path / "run"
    _ok(["track", clip, *TINY, "--out", run])
    (run / "notes.txt").write_text("my notes")
    before = _checksums(run)
    _refused(["track", clip, *TINY, "--out", run], "notes.txt", run)
    assert _checksums(run) == before
    stray = tmp_path / "thesis"  # a stray marker beside a thesis
    stray.mkdir()
    (stray / ".artrack-run").write_text("")
    (stray / "thesis.tex").write_text("\\documentclass{book}")
    _refused(["track", clip, *TINY, "--out", stray], "thesis.tex")
    assert (stray / "thesis.tex").read_text() == "\\documentclass{book}"


def test_sweeps_refuse_a_track_run_folder(files):
    run = files["run"]
    before = _checksums(run)
    _refused(["sweep", "default", *SWEEP, "--dry-run", "--out", run], "run folder of 'artrack track'")
    _refused(["sweep", "default", *SWEEP, "--out", run], "run folder of 'artrack track'")
    _refused(["study", "default", "--train", files["clip"], "--out", run, "-q"], "run folder of 'artrack track'")
    assert _checksums(run) == before


# --------------------------------------------------------------------------- re-running onto its own output
def test_rerunning_onto_its_own_output_works(files, tmp_path):
    clip, run = files["clip"], files["run"]
    own_run = tmp_path / "run"
    for _ in range(2):
        _ok(["track", clip, *TINY, "--out", own_run])
        _ok(["track", "--config", own_run / "config.toml"])  # its own config, its own folder
        _ok(["learn", clip, "--no-calibrate", "-q", "--out", tmp_path / "lib.json"])
        _ok(["view", run, "--out", tmp_path / "view.html"])
        _ok(["render", run, "--out", tmp_path / "v.gif", "-q"])
        _ok(["simulate", clip, "--frames", "3", "--out", tmp_path / "c.npz"])
        _ok(["show-frame", clip, "--out", tmp_path / "f.png"])
        for fig in ("s.png", "s.pdf", "s.svg"):
            _ok(["samples", "--count", "3", "--prior", "angular", "--out", tmp_path / fig,
                 "--json-out", tmp_path / "s.json"])


def test_rerunning_a_sweep_and_the_demo_onto_their_folders_works(tmp_path):
    sw = tmp_path / "sw"
    for _ in range(2):
        _ok(["sweep", "default", *SWEEP, "--out", sw])
        _ok(["sweep", "default", *SWEEP, "--dry-run", "--out", sw])
    (sw / "notes.txt").write_text("mine")  # beside a sweep's files: left alone
    _ok(["sweep", "default", *SWEEP, "--out", sw])
    assert (sw / "notes.txt").read_text() == "mine"
    demo = tmp_path / "demo"
    for _ in range(2):
        _ok(["demo", "--frames", "3", "--particles", "20", "-q", "--out", demo])
    assert sorted(p.name for p in demo.iterdir()) == [".artrack-folder", "angular", "errors.png", "projected",
                                                      "tangent"]


def test_an_mp4_render_is_recognised_and_replaced(files, tmp_path):
    """The MP4's ``comment`` tag marks it as artrack's (needs the video extra's ffmpeg)."""
    pytest.importorskip("imageio_ffmpeg", reason="the video extra (imageio-ffmpeg) writes MP4")
    from artrack.io.outputs import written_by_artrack

    video = tmp_path / "v.mp4"
    for _ in range(2):
        _ok(["render", files["run"], "--out", video, "-q"])
        assert written_by_artrack(video)
    mine = tmp_path / "mine.mp4"
    mine.write_bytes(video.read_bytes().replace(b"artrack ", b"another "))
    before = _sha(mine)
    _refused(["render", files["run"], "--out", mine, "-q"], mine, "not written by artrack")
    assert _sha(mine) == before
