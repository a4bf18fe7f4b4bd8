"""Every input surface of the command line on hostile files (issue 34): a FIFO, /dev/zero, text nested
5,000 deep, invalid UTF-8. Each command runs in a subprocess with a timeout (a FIFO would block for ever,
/dev/zero grow memory without end): exit 2, one line on stderr naming the path, no traceback, in time."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

TIMEOUT = 60


def _artrack(args, cwd):
    r = subprocess.run([sys.executable, "-m", "artrack", *map(str, args)], capture_output=True, text=True,
                       timeout=TIMEOUT, cwd=cwd, stdin=subprocess.DEVNULL)
    return r


def _refused(args, path, cwd):
    r = _artrack(args, cwd)
    err = r.stderr.strip()
    assert r.returncode == 2, (args, r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr and err.startswith("error:"), err
    assert err.count("\n") == 0, err  # one line
    assert str(path) in err, err
    return err


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    from artrack import default_motion, write_bvh

    path = tmp_path_factory.mktemp("clip") / "builtin.bvh"
    write_bvh(path, default_motion())
    return path


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    from artrack.io.rundir import save_run
    from artrack.tracking.clip import prepare_clip
    from artrack.tracking.config import TrackConfig
    from artrack.tracking.run import run_tracking

    clip = prepare_clip(None, 4, points=100)
    result = run_tracking(clip, TrackConfig.paper(prior="angular", particles=8), 0)
    return save_run(tmp_path_factory.mktemp("run") / "run", result, clip)


HOSTILE = ("fifo", "zero", "deep", "utf8")


def _hostile(tmp_path, kind: str, name: str, syntax: str):
    """A hostile input file ``name`` in ``tmp_path``: a FIFO, a link to /dev/zero, a text nested 5,000 deep
    (``syntax``: "toml", "json" or "bvh"), or a file that is not UTF-8."""
    p = tmp_path / name
    if kind == "fifo":
        os.mkfifo(p)
    elif kind == "zero":
        os.symlink("/dev/zero", p)
    elif kind == "deep":
        text = {"toml": "a = " + "[" * 5000 + "]" * 5000, "json": "[" * 5000 + "]" * 5000,
                "bvh": "HIERARCHY\n" + "{\n" * 5000}[syntax]
        p.write_text(text + "\n")
    else:
        p.write_bytes({"toml": b'prior = "\xff\xfe"\n', "json": b'{"rows": "\xff"}',
                       "bvh": b"HIERARCHY\n\xff\xfe\x00ROOT\n"}[syntax])
    return p


SURFACES = {
    # name: (file name, syntax, command given the path P, the clip C and an output O)
    "config": ("cfg.toml", "toml", lambda P, C, O: ["track", "--config", P, "--out", O]),
    "library": ("lib.json", "json", lambda P, C, O: ["track", C, "--library", P, "--frames", "3", "--out", O]),
    "joint-map": ("map.toml", "toml", lambda P, C, O: ["inspect", C, "--joint-map", P]),
    "inspect": ("clip.bvh", "bvh", lambda P, C, O: ["inspect", P]),
    "learn-clips": ("clip.bvh", "bvh", lambda P, C, O: ["learn", P, "--out", O + ".json"]),
    "learn-rows": ("rows.json", "json", lambda P, C, O: ["learn", "--rows", P]),
    "bvh-clip": ("clip.bvh", "bvh", lambda P, C, O: ["track", P, "--out", O]),
    "points": ("clouds.npz", "bvh", lambda P, C, O: ["track", "--points", P, "--out", O]),
}


@pytest.mark.parametrize("kind", HOSTILE)
@pytest.mark.parametrize("surface", list(SURFACES))
def test_each_surface_refuses_a_hostile_file(tmp_path, clip, surface, kind):
    name, syntax, command = SURFACES[surface]
    if surface == "points" and kind in ("deep", "utf8"):
        name = "cloud.ply"  # a text the PLY reader refuses
    path = _hostile(tmp_path, kind, name, syntax)
    out = tmp_path / "out"
    _refused(command(path, clip, str(out)), path, tmp_path)
    assert not out.exists()


@pytest.mark.parametrize("kind", HOSTILE)
def test_view_refuses_a_run_whose_metrics_are_hostile(tmp_path, run_dir, kind):
    run = tmp_path / "run"
    shutil.copytree(run_dir, run)
    (run / "metrics.json").unlink()
    path = _hostile(run, kind, "metrics.json", "json")
    _refused(["view", run, "--out", tmp_path / "v.html"], path, tmp_path)
    assert not (tmp_path / "v.html").exists()


def test_view_names_a_metric_of_the_wrong_type(tmp_path, run_dir):
    run = tmp_path / "run"
    shutil.copytree(run_dir, run)
    m = json.loads((run / "metrics.json").read_text())
    m["error_m"] = "abc"
    (run / "metrics.json").write_text(json.dumps(m))
    err = _refused(["view", run, "--out", tmp_path / "v.html"], run / "metrics.json", tmp_path)
    assert "key 'error_m' must be a number or null, got 'abc' (str)" in err


def test_view_refuses_an_estimate_that_is_a_fifo(tmp_path, run_dir):
    run = tmp_path / "run"
    shutil.copytree(run_dir, run)
    (run / "estimate.npz").unlink()
    os.mkfifo(run / "estimate.npz")
    err = _refused(["view", run, "--out", tmp_path / "v.html"], run / "estimate.npz", tmp_path)
    assert "named pipe" in err


def test_a_points_folder_with_a_fifo_frame_is_refused(tmp_path):
    d = tmp_path / "frames"
    d.mkdir()
    os.mkfifo(d / "0001.ply")
    err = _refused(["track", "--points", d, "--out", tmp_path / "out"], d / "0001.ply", tmp_path)
    assert "named pipe" in err


def test_a_joint_map_that_breaks_the_chain_is_refused(tmp_path, clip):
    from artrack.io.bvh import read_bvh

    names = read_bvh(clip).skeleton.joint_names
    jm = tmp_path / "map.toml"
    jm.write_text(f'pelvis = "{names[4]}"\nhead = "{names[0]}"\n')
    err = _refused(["inspect", clip, "--joint-map", jm], "joint_map", tmp_path)
    assert "is not below" in err
    dup = tmp_path / "dup.toml"
    dup.write_text(f'l_wrist = "{names[5]}"\nr_wrist = "{names[5]}"\n')
    err = _refused(["inspect", clip, "--joint-map", dup], "joint_map", tmp_path)
    assert f"'l_wrist' and 'r_wrist' are both mapped to the joint '{names[5]}'" in err


def test_a_config_value_of_the_wrong_type_names_the_key(tmp_path):
    cfg = tmp_path / "run.toml"
    cfg.write_text("points = 1e3\n")
    err = _refused(["track", "--config", cfg, "--out", tmp_path / "out"], cfg, tmp_path)
    assert "key 'points' must be a path (string), got 1000.0 (float)" in err
