"""Where artrack may write (issue 34): new paths, its own files and folders; never an input, a special file or a
user's file; errors that name the user's path, never a temporary one."""

from __future__ import annotations

import json
import os
import socket

import numpy as np
import pytest

from artrack.errors import ArgumentError, RunDirError, SweepError, SweepSettingsError
from artrack.io import outputs
from artrack.io._files import atomic_path, write_text_atomic
from artrack.io._rundir_atomic import MARKER, check_out_dir, run_manifest, staged_dir


def _mpl():
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure()
    fig.subplots().plot([0, 1])
    return fig


# --------------------------------------------------------------------------- special files
def test_special_files_are_named_by_kind_and_never_opened(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    link = tmp_path / "link.html"
    link.symlink_to(fifo)
    assert outputs.special_kind(fifo) == "a named pipe (FIFO)"
    assert outputs.special_kind("/dev/null") == "a character device"
    assert outputs.special_kind(tmp_path) is None and outputs.special_kind(tmp_path / "none") is None
    with pytest.raises(ArgumentError, match=r"pipe is a named pipe \(FIFO\), not a regular file"):
        outputs.check_output_file(fifo)  # would block forever if it were opened
    with pytest.raises(ArgumentError, match=r"link.html -> .*pipe is a named pipe"):
        outputs.check_output_file(link)
    with pytest.raises(ArgumentError, match="/dev/null is a character device"):
        outputs.check_output_file("/dev/null")
    assert fifo.is_fifo()


def test_a_socket_is_refused(tmp_path):
    path = tmp_path / "s.sock"
    srv = socket.socket(socket.AF_UNIX)
    try:
        srv.bind(str(path))
        with pytest.raises(ArgumentError, match="is a socket"):
            outputs.check_output_file(path, option="--json-out")
    finally:
        srv.close()


# --------------------------------------------------------------------------- inputs
def test_an_input_is_refused_naming_both(tmp_path):
    clip = tmp_path / "clip.bvh"
    clip.write_text("HIERARCHY")
    alias = tmp_path / "alias.json"
    os.link(clip, alias)  # another name, the same file
    for out in (clip, alias):
        with pytest.raises(ArgumentError, match=f"--out {out} is the clip {clip}: artrack never writes over its "
                                                "input"):
            outputs.check_output_file(out, [("the clip", clip)])
    assert clip.read_text() == "HIERARCHY"


def test_a_file_of_an_input_folder_is_refused_a_new_one_is_not(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "estimate.npz").write_bytes(b"PK")
    with pytest.raises(ArgumentError, match="a file of the run folder"):
        outputs.check_output_file(run / "estimate.npz", [("the run folder", run)])
    assert outputs.check_output_file(run / "view.html", [("the run folder", run)]) == run / "view.html"


def test_two_outputs_at_one_path(tmp_path):
    with pytest.raises(ArgumentError, match="--out and --json-out are the same file"):
        outputs.check_distinct([("--out", tmp_path / "a"), ("--json-out", tmp_path / "." / "a")])
    outputs.check_distinct([("--out", tmp_path / "a"), ("--json-out", None)])


# --------------------------------------------------------------------------- whose file
@pytest.mark.parametrize("name, content", [("notes.txt", "my notes"), ("report.json", '{"format": "mine"}'),
                                           ("page.html", "<html><meta name='x'></html>"), ("a.png", "\x89PNG"),
                                           ("lib.json", '{"a": 1, "format": "artrack-prior-library"}')])
def test_a_users_file_is_refused_unchanged(tmp_path, name, content):
    f = tmp_path / name
    f.write_text(content)
    with pytest.raises(ArgumentError) as info:
        outputs.check_output_file(f)
    assert str(info.value) == f"{f} exists and was not written by artrack; choose another --out or remove it"
    assert f.read_text() == content


def test_artracks_own_files_are_recognised_by_their_content(tmp_path):
    from artrack.io._json import write_json

    write_json(tmp_path / "lib.json", {"format": "artrack-prior-library", "x": 1})
    (tmp_path / "v.html").write_text('<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
                                     '<meta name="generator" content="artrack view">\n')
    fig = _mpl()
    for suffix in ("png", "pdf", "svg", "eps"):
        fig.savefig(tmp_path / f"f.{suffix}", metadata=outputs.figure_metadata(f"f.{suffix}"))
        fig.savefig(tmp_path / f"plain.{suffix}")  # matplotlib's own marks: not artrack's
    import imageio.v2 as imageio

    for name, comment in (("v.gif", outputs.TAG.encode()), ("plain.gif", None)):
        kw = {} if comment is None else {"comment": comment}
        w = imageio.get_writer(tmp_path / name, mode="I", duration=100, loop=0, **kw)
        for i in range(2):
            w.append_data(np.full((8, 8, 3), 40 * i, np.uint8))
        w.close()
    from artrack.io import save_npz

    save_npz(tmp_path / "c.npz", [np.zeros((2, 3))], generator=outputs.TAG)
    save_npz(tmp_path / "plain.npz", [np.zeros((2, 3))], source="x")
    mine = ["lib.json", "v.html", "f.png", "f.pdf", "f.svg", "f.eps", "v.gif", "c.npz"]
    for name in mine:
        assert outputs.written_by_artrack(tmp_path / name), name
        outputs.check_output_file(tmp_path / name)
    for name in ("plain.png", "plain.pdf", "plain.svg", "plain.eps", "plain.gif", "plain.npz"):
        assert not outputs.written_by_artrack(tmp_path / name), name
    # by content, not by name: artrack's PNG renamed is still its own; a user's file named like one is not
    os.rename(tmp_path / "f.png", tmp_path / "f.dat")
    assert outputs.written_by_artrack(tmp_path / "f.dat")
    assert outputs.figure_metadata("x.jpg") is None and outputs.figure_metadata("x.PNG") == {"Software": outputs.TAG}


def test_a_folder_or_an_unwritable_place_is_refused(tmp_path):
    with pytest.raises(ArgumentError, match="is a folder; give a file name"):
        outputs.check_output_file(tmp_path)
    f = tmp_path / "f"
    f.write_text("x")
    with pytest.raises(ArgumentError, match="is not a folder"):
        outputs.check_output_file(f / "x.json")
    with pytest.raises(ArgumentError, match="cannot write"):
        outputs.check_output_file("/proc/artrack.json")


# --------------------------------------------------------------------------- folders
def test_a_folder_rule_new_empty_own_or_refused(tmp_path):
    writes = ["report.md", "runs/", "clip/fig.png"]
    assert outputs.check_folder(tmp_path / "new", "sweep", writes) == set()
    (tmp_path / "empty").mkdir()
    assert outputs.check_folder(tmp_path / "empty", "sweep", writes) == set()
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "report.md").write_text("my report")
    with pytest.raises(ArgumentError, match="is a folder artrack did not make .it holds report.md."):
        outputs.check_folder(mine, "sweep", writes)
    outputs.claim_folder(tmp_path / "own", "sweep", writes)
    assert json.loads((tmp_path / "own" / outputs.FOLDER_MARKER).read_text())["files"] == sorted(writes)
    assert outputs.check_folder(tmp_path / "own", "sweep", writes) == set(writes)
    with pytest.raises(ArgumentError, match="is the folder of an artrack sweep, not of a demo"):
        outputs.check_folder(tmp_path / "own", "demo", writes)
    # an unlisted file at a path the command writes is refused by name; other files are left alone
    (tmp_path / "own" / "notes.txt").write_text("mine")
    outputs.check_folder(tmp_path / "own", "sweep", writes)
    outputs.check_folder(tmp_path / "own", "sweep", writes + ["extra.md"])  # not there yet: a new path
    (tmp_path / "own" / "extra.md").write_text("mine")
    with pytest.raises(ArgumentError, match="holds extra.md, which artrack did not write there"):
        outputs.check_folder(tmp_path / "own", "sweep", writes + ["extra.md"])
    outputs.claim_folder(tmp_path / "own", "sweep", ["more.md"])  # claiming adds to the list
    assert "report.md" in outputs.folder_manifest(tmp_path / "own")[1]


def test_a_folder_that_is_a_file_or_a_pipe_is_refused(tmp_path):
    fifo = tmp_path / "p"
    os.mkfifo(fifo)
    with pytest.raises(ArgumentError, match=r"exists and is a named pipe \(FIFO\), not a folder"):
        outputs.check_folder(fifo, "sweep", [])
    with pytest.raises(RunDirError, match=r"exists and is a named pipe \(FIFO\), not a folder"):
        check_out_dir(fifo)


def test_an_input_where_a_folder_writes_is_refused(tmp_path):
    outputs.claim_folder(tmp_path / "own", "sweep", ["runs/", "config.toml"])
    (tmp_path / "own" / "runs").mkdir()
    clip = tmp_path / "own" / "runs" / "clip.bvh"
    clip.write_text("x")
    with pytest.raises(ArgumentError, match="would write over the clip"):
        outputs.check_folder(tmp_path / "own", "sweep", ["runs/"], inputs=[("the clip", clip)])
    other = tmp_path / "own" / "clip.bvh"
    other.write_text("x")
    outputs.check_folder(tmp_path / "own", "sweep", ["runs/"], inputs=[("the clip", other)])


# --------------------------------------------------------------------------- run folders
def test_a_run_folder_with_a_users_file_is_refused_by_name(tmp_path):
    run = tmp_path / "run"
    with staged_dir(run) as stage:
        (stage / "metrics.json").write_text("{}")
    assert run_manifest(run) == {"metrics.json"}
    (run / "notes.txt").write_text("mine")
    with pytest.raises(RunDirError, match="holds notes.txt beside the run's own files"):
        check_out_dir(run)
    with pytest.raises(RunDirError, match="notes.txt"):
        with staged_dir(run):
            pass
    assert (run / "notes.txt").read_text() == "mine"


def test_a_stray_marker_stands_for_the_files_track_writes(tmp_path):
    d = tmp_path / "thesis"
    d.mkdir()
    (d / MARKER).write_text("")
    (d / "thesis.tex").write_text("\\documentclass{article}")
    with pytest.raises(RunDirError, match="holds thesis.tex beside"):
        check_out_dir(d)
    assert (d / "thesis.tex").read_text() == "\\documentclass{article}"
    assert "config.toml" in run_manifest(d) and "estimate.npz" in run_manifest(d)
    (d / "thesis.tex").unlink()
    (d / "config.toml").write_text("")
    check_out_dir(d)  # an old run folder: its marker lists no files, config.toml is a run's


# --------------------------------------------------------------------------- errors name the user's path
def test_os_errors_name_the_destination_never_the_temporary_file(tmp_path):
    dest = tmp_path / "p.json"
    dest.mkdir()  # os.replace(tmp, dest) fails: a folder is there
    with pytest.raises(OSError) as info:
        write_text_atomic(dest, "{}")
    assert str(dest) in str(info.value) and ".partial" not in str(info.value)
    with pytest.raises(OSError) as info:
        with atomic_path(tmp_path / "q.json") as tmp:
            raise OSError(28, "No space left on device", str(tmp))
    assert str(info.value) == f"[Errno 28] No space left on device: '{tmp_path / 'q.json'}'"
    with pytest.raises(OSError) as info:
        with atomic_path(tmp_path / "r.png") as tmp:
            raise OSError(f"cannot write {tmp}")  # a library's own message
    assert str(info.value) == f"cannot write {tmp_path / 'r.png'}"
    assert [p.name for p in tmp_path.iterdir()] == ["p.json"]


def test_os_errors_in_a_staged_run_folder_name_the_run_folder(tmp_path):
    with pytest.raises(OSError) as info:
        with staged_dir(tmp_path / "run") as stage:
            raise OSError(28, "No space left on device", str(stage / "estimate.npz"))
    assert str(info.value).endswith(f"'{tmp_path / 'run' / 'estimate.npz'}'")
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- sweep folders
def test_sweep_folders(tmp_path):
    from artrack.experiments.sweep.folder import check_sweep_folder, claim_sweep_folder, is_sweep_folder

    user = tmp_path / "user"
    user.mkdir()
    (user / "report.md").write_text("mine")
    with pytest.raises(SweepError, match="folder artrack did not make"):
        check_sweep_folder(user, ["walk"])
    run = tmp_path / "run"
    with staged_dir(run) as stage:
        (stage / "config.toml").write_text("")
    with pytest.raises(SweepError, match="is a run folder of 'artrack track', not a sweep folder"):
        check_sweep_folder(run, ["walk"])
    old = tmp_path / "old"  # a sweep folder from before the marker: its sweep.json
    old.mkdir()
    (old / "sweep.json").write_text(json.dumps({"fingerprint": {"clips": {}}}))
    (old / "report.md").write_text("# an old sweep's report")
    assert is_sweep_folder(old)
    check_sweep_folder(old, ["walk"])
    claim_sweep_folder(old, ["walk"])
    (old / "walk").mkdir()
    (old / "jump").mkdir()
    (old / "jump" / "fig4.png").write_text("a user's figure")
    check_sweep_folder(old, ["walk"])
    with pytest.raises(SweepError, match="holds jump/fig4.png, which artrack did not write"):
        check_sweep_folder(old, ["walk", "jump"])  # a new clip whose folder holds a user's file
    orphan = tmp_path / "orphan"
    (orphan / "runs").mkdir(parents=True)
    (orphan / "runs" / "a.json").write_text("{}")
    with pytest.raises(SweepSettingsError, match="--adopt"):
        check_sweep_folder(orphan, ["walk"])
    check_sweep_folder(orphan, ["walk"], adopt=True)
