"""Issue 31, input mistakes: clouds or an image given as the clip say --points; no input says what to give."""

from __future__ import annotations

import os

import numpy as np
import pytest
from typer.testing import CliRunner

from artrack.cli._advice import clip_mistake
from artrack.cli.app import app
from artrack.io.pointclouds import save_npz

runner = CliRunner()

PNG = b"\x89PNG\r\n\x1a\n" + b"\0" * 40
JPEG = b"\xff\xd8\xff\xe0" + b"\0" * 40


def _clouds(tmp_path, name="clouds.npz"):
    f = tmp_path / name
    save_npz(f, [np.zeros((10, 3)), np.ones((10, 3))])
    return f


def _track(*args):
    return runner.invoke(app, ["track", *map(str, args)])


@pytest.mark.parametrize("name, data, what", [
    ("clouds.npz", None, "point clouds"),
    ("cloud.ply", b"ply\nformat ascii 1.0\nelement vertex 0\nend_header\n", "point clouds (a PLY file)"),
    ("cloud.npy", None, "point clouds (a NumPy .npy array)"),
    ("cloud.pcd", b"# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n", "point clouds (a PCD file)"),
    ("depth.png", PNG, "an image (PNG)"),
    ("photo.jpg", JPEG, "an image (JPEG)"),
])
def test_clouds_or_an_image_given_as_the_clip_say_use_points(tmp_path, name, data, what):
    f = tmp_path / name
    if name.endswith(".npz"):
        _clouds(tmp_path, name)
    elif name.endswith(".npy"):
        np.save(f, np.zeros((10, 3)))
    else:
        f.write_bytes(data)
    out = tmp_path / "run"
    r = _track(f, "--out", out)
    assert r.exit_code == 2, r.output
    assert what in r.output and "use --points FILE" in r.output, r.output
    assert "MOTION" not in r.output and "truncated" not in r.output
    assert not out.exists()  # refused before anything was written


@pytest.mark.parametrize("name, data, what", [
    ("clip.bvh", b"PK\x03\x04" + b"\0" * 30, "point clouds (a zip archive"),  # a renamed .npz
    ("clip.bvh", PNG, "an image (PNG)"),
    ("noext", b"ply\r\nformat binary_little_endian 1.0\n", "point clouds (a PLY file)"),
])
def test_the_bytes_decide_whatever_the_suffix(tmp_path, name, data, what):
    f = tmp_path / name
    f.write_bytes(data)
    advice = clip_mistake(f)
    assert advice is not None and what in advice and "--points" in advice
    r = _track(f, "--out", tmp_path / "run")
    assert r.exit_code == 2 and what in r.output


def test_a_bvh_is_not_a_mistake_whatever_its_suffix(tmp_path):
    f = tmp_path / "clip.png"
    f.write_text("HIERARCHY\nROOT Hips\n{\n")
    assert clip_mistake(f) is None
    assert clip_mistake(tmp_path / "missing.bvh") is None  # left to the reader, which names the problem
    g = tmp_path / "clip.bvh"
    g.write_text("garbage")
    assert clip_mistake(g) is None


def test_a_folder_given_as_the_clip_says_points(tmp_path):
    d = tmp_path / "frames"
    d.mkdir()
    advice = clip_mistake(d)
    assert "is a folder" in advice and "--points FOLDER" in advice


def test_a_fifo_given_as_the_clip_is_never_opened_for_advice(tmp_path):
    fifo = tmp_path / "clouds.npz"
    os.mkfifo(fifo)
    # by suffix, without reading it (a FIFO would block): the advice, or the reader's own refusal
    assert "use --points FILE" in clip_mistake(fifo)


def test_demo_gives_the_same_advice(tmp_path):
    f = _clouds(tmp_path)
    r = runner.invoke(app, ["demo", str(f), "--out", str(tmp_path / "d")])
    assert r.exit_code == 2 and "use --points FILE" in r.output


def test_track_with_no_input_says_what_to_give(tmp_path):
    out = tmp_path / "run"
    r = _track("--out", out)
    assert r.exit_code == 2
    assert "--points" in r.output and "artrack demo" in r.output and "CLIP.bvh" in r.output
    assert not out.exists()  # the built-in motion only on request (artrack demo), never silently
