"""Issue 31, the viewer without a recording: the fit measure per frame and the lost frames, where no error curve is.

The payload is checked in Python (the page's own decoding, as tests/viz/test_viewer.py does), the page's
script is run in Node with a stand-in for the DOM and the canvas (``viewer_harness.js``; skipped without
Node), and in headless Chromium where it is installed.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest

from artrack.io.rundir import load_run, save_run
from artrack.tracking.config import user_config
from artrack.viz.viewer import viewer_data, write_viewer

from .test_viewer import _body, _decode, needs_browser

NODE = shutil.which("node")
HARNESS = Path(__file__).with_name("viewer_harness.js")
LOST = 3  # the frame whose cloud is moved away from the person: the track explains none of it


@pytest.fixture(scope="module")
def clouds_run(tmp_path_factory):
    """A clouds-only run (recorded clouds, no truth: ``track --points FILE --init CLIP``) with one lost frame."""
    from artrack.core.humans import default_motion
    from artrack.io.pointclouds import load_point_clouds, save_npz
    from artrack.tracking.clip import prepare_clip
    from artrack.tracking.points import track_recorded

    d = tmp_path_factory.mktemp("clouds")
    clip = prepare_clip(None, 7, points=300)
    clouds = [p + ([4.0, 0.0, 0.0] if t == LOST else 0.0) for t, p in enumerate(clip.points)]
    save_npz(d / "clouds.npz", clouds)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the lost frame's warning
        result, rclip = track_recorded(load_point_clouds(d / "clouds.npz"), default_motion(),
                                       config=user_config(particles=20, layers=1, recovery=False))
    assert result.truth is None and LOST in result.metrics["lost_frames"]
    return save_run(d / "run", result, rclip), result


def test_the_payload_holds_the_fit_series_and_the_lost_frames(clouds_run):
    run_dir, result = clouds_run
    data = viewer_data(run_dir)
    meta = data["meta"]
    assert meta["curve"] == "fit"
    assert meta["fit"]["lost_frames"] == result.metrics["lost_frames"] and meta["fit"]["near_m"] == 0.03
    raw = {}
    import base64
    import zlib

    blob = zlib.decompress(base64.b64decode(data["blob"]))
    for name in ("fit_share", "fit_distance", "error"):
        e = meta["arrays"][name]
        raw[name] = np.frombuffer(blob, "<f4", count=int(np.prod(e["shape"])), offset=e["offset"])
    T = result.positions.shape[0]
    assert raw["fit_share"].shape == (T,) and np.isnan(raw["fit_share"][0]) and np.all(np.isnan(raw["error"]))
    np.testing.assert_allclose(raw["fit_share"][1:], result.metrics["fit_share_per_frame"], atol=1e-6)
    np.testing.assert_allclose(raw["fit_distance"][1:], result.metrics["fit_distance_per_frame_m"], atol=1e-6)
    assert raw["fit_share"][LOST] < 0.05  # the lost frame explains (almost) none of its points


def test_a_run_with_a_recording_keeps_its_error_curve(tmp_path):
    from artrack.tracking.clip import prepare_clip
    from artrack.tracking.run import run_tracking

    clip = prepare_clip(None, 4, points=200)
    result = run_tracking(clip, user_config(particles=10, layers=1, recovery=False), 0, warm_up=False)
    meta = viewer_data(save_run(tmp_path / "run", result, clip))["meta"]
    assert meta["curve"] == "error" and meta["fit"] is not None  # the fit is there too, the error is plotted


def test_a_run_in_a_camera_frame_is_shown_upright(clouds_run, tmp_path):
    """Outputs in the input's frame (a camera's: Y down) are turned by ``to_canonical`` for the page."""
    from dataclasses import replace

    from artrack.tracking.frames import homogeneous

    run_dir, _ = clouds_run
    run = load_run(run_dir)
    flip = np.diag([1.0, -1.0, -1.0])  # canonical = flip @ input
    down = replace(run, positions=run.positions @ flip, points=[p @ flip for p in run.points],
                   camera_centre=flip @ run.camera_centre, to_canonical=homogeneous(flip))
    shown, _, _, meta = _decode(viewer_data(down))
    assert meta["turned_to_canonical"]
    np.testing.assert_allclose(shown["positions"], run.positions, atol=1e-3)  # upright again, to the millimetre


def _harness(page, frame):
    res = subprocess.run([NODE, str(HARNESS), str(page), str(frame)], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr[-2000:]
    return json.loads(res.stdout)


@pytest.mark.skipif(NODE is None, reason="Node.js not found: the page's script is checked in a browser only")
def test_the_page_plots_the_fit_and_marks_the_lost_frames(clouds_run, tmp_path):
    page = write_viewer(clouds_run[0], tmp_path / "view.html")
    out = _harness(page, LOST)
    assert out["body"].get("status") == "ready" and "error" not in out["body"], out["body"]
    assert out["body"]["curve"] == "fit" and out["body"]["frame"] == str(LOST)
    assert "LOST" in out["label"] and "near the skin" in out["label"]
    assert any("within 3 cm of the skin" in t for t in out["texts"]) and "lost frames" in out["texts"]
    assert not any("no recorded skeleton" in t for t in out["texts"])
    fine = _harness(page, 1)
    assert "LOST" not in fine["label"] and "fit" in fine["label"]


@pytest.mark.skipif(NODE is None, reason="Node.js not found: the page's script is checked in a browser only")
def test_the_page_of_a_recorded_run_still_plots_its_error(tmp_path):
    from artrack.tracking.clip import prepare_clip
    from artrack.tracking.run import run_tracking

    clip = prepare_clip(None, 4, points=200)
    result = run_tracking(clip, user_config(particles=10, layers=1, recovery=False), 0, warm_up=False)
    page = write_viewer(save_run(tmp_path / "run", result, clip), tmp_path / "view.html")
    out = _harness(page, 2)
    assert out["body"]["status"] == "ready" and out["body"]["curve"] == "error" and "error" in out["label"]


@needs_browser
def test_chromium_draws_the_fit_curve(clouds_run, tmp_path):
    page = write_viewer(clouds_run[0], tmp_path / "view.html")
    body = _body(tmp_path, f"{page.as_uri()}?frame={LOST}")
    assert body.get("data-status") == "ready" and "data-error" not in body, body
    assert body.get("data-curve") == "fit"
