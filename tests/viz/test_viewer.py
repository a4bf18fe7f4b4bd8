"""The run viewer (``artrack view``): its data round-trips, and the page renders in a real browser.

The browser tests open the page in headless Chromium (the Debian package
``chromium``; ``make browser`` installs it when run as root) and skip with the
reason when it is absent. They check what a person would: the canvas is not
blank, another frame (``?frame=N``) is another picture, the page reports no
script error, and it makes no network request — neither one the page's
Content-Security-Policy blocked (the page marks those in its DOM) nor one that
reached Chromium's network stack (its net log; Chromium's own background
requests carry no page initiator and are not counted).
"""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
import subprocess
import zlib

import numpy as np
import pytest

from artrack.tracking.config import TrackConfig
from artrack.tracking.clip import prepare_clip
from artrack.tracking.run import run_tracking
from artrack.io.rundir import load_run, save_run
from artrack.viz.viewer import viewer_data, viewer_html, write_viewer

BROWSER = next((b for b in (shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome")) if b), None)
needs_browser = pytest.mark.skipif(BROWSER is None, reason="headless Chromium not found: install the Debian "
                                   "package 'chromium' (make browser, as root) to run the browser tests")
FRAMES = 12


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    clip = prepare_clip(None, FRAMES, points=400, sensor_seed=1)
    result = run_tracking(clip, TrackConfig.paper(prior="angular", particles=30), 0)
    return save_run(tmp_path_factory.mktemp("run") / "run", result, clip), clip


def _decode(data):
    """The page's decoding, in NumPy: the blob's arrays in metres (points per frame)."""
    meta = data["meta"]
    raw = zlib.decompress(base64.b64decode(data["blob"]))
    out = {}
    for name, e in meta["arrays"].items():
        n = int(np.prod(e["shape"]))
        out[name] = np.frombuffer(raw, dtype="<" + {"int16": "i2", "uint32": "u4", "float32": "f4"}[e["dtype"]],
                                  count=n, offset=e["offset"]).reshape(e["shape"])
    origin, q = np.array(meta["origin"]), meta["quantum"]
    clouds, k = [], 0
    for c in out["counts"]:
        d = out["points"][k:k + c]
        clouds.append(origin + q * np.cumsum(d, axis=0, dtype=np.int16))  # int16 sums wrap, as in the page
        k += c
    res = {n: origin + q * out[n].astype(float) for n in ("positions", "truth", "truth_positions") if n in out}
    return res, clouds, out["error"], meta


def test_the_data_round_trips_to_a_millimetre(run_dir):
    path, clip = run_dir
    run = load_run(path)
    arrays, clouds, err, meta = _decode(viewer_data(run, max_points=150))
    assert meta["frames"] == FRAMES
    np.testing.assert_allclose(arrays["positions"], run.positions, atol=0.5e-3 + 1e-9)
    np.testing.assert_allclose(arrays["truth"], run.truth, atol=0.5e-3 + 1e-9)
    np.testing.assert_allclose(arrays["truth_positions"][:, clip.model.end_effectors], run.truth, atol=0.5e-3 + 1e-9)
    np.testing.assert_allclose(meta["radii"], clip.model.radii, atol=1e-4)
    assert meta["radii_from_run"]
    for shown, full in zip(clouds, run.points):
        assert len(shown) == min(150, len(full))
        # every point shown is one of the frame's points, to the quantum
        nearest = np.min(np.linalg.norm(shown[:, None] - full[None], axis=-1), axis=1)
        assert nearest.max() <= np.sqrt(3) * 0.5e-3 + 1e-9
    assert np.isnan(err[0])
    np.testing.assert_allclose(err[1:], run.error_per_frame, rtol=1e-6)


def test_a_run_folder_without_radii_still_opens(run_dir, tmp_path):
    # folders written before save_run kept the radii: the viewer falls back to the default skin
    path, clip = run_dir
    old = tmp_path / "old"
    shutil.copytree(path, old)
    with np.load(old / "estimate.npz") as z:
        arrays = {k: z[k] for k in z.files if k not in ("radii", "truth_positions")}
    np.savez_compressed(old / "estimate.npz", **arrays)
    run = load_run(old)
    assert run.radii is None and run.truth_positions is None
    meta = viewer_data(run)["meta"]
    assert not meta["radii_from_run"] and "truth_positions" not in meta["arrays"]
    assert len(meta["radii"]) == len(run.bones) and min(meta["radii"]) > 0


def test_the_page_is_one_self_contained_file(run_dir, tmp_path):
    html = viewer_html(run_dir[0])
    assert "Content-Security-Policy" in html and "default-src 'none'" in html
    # nothing is loaded from anywhere: no src/href attribute, no URL to fetch
    assert not re.search(r"""\b(src|href)\s*=""", html)
    assert not re.search(r"https?://", html)
    assert "{{__" not in html
    out = write_viewer(run_dir[0], tmp_path / "v.html")
    assert out.read_text() == html


# --------------------------------------------------------------------------- in Chromium
def _chromium(tmp_path, url, *args, timeout=90):
    flags = [BROWSER, "--headless", "--disable-gpu", "--hide-scrollbars", "--no-first-run",
             "--no-default-browser-check", "--disable-extensions", "--disable-background-networking",
             f"--user-data-dir={tmp_path / 'profile'}", "--window-size=800,600", "--virtual-time-budget=8000"]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        flags.append("--no-sandbox")  # Chromium refuses to run its sandbox as root
    try:
        return subprocess.run(flags + list(args) + [url], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        pytest.fail(f"headless Chromium did not finish within {timeout} s on {url}")


def _screenshot(tmp_path, url, name):
    from PIL import Image

    png = tmp_path / name
    res = _chromium(tmp_path, url, f"--screenshot={png}")
    assert png.is_file(), f"no screenshot from Chromium: {res.stderr[-2000:]}"
    with Image.open(png) as im:
        return np.asarray(im.convert("RGB")).astype(int)


def _body(tmp_path, url, *args):
    res = _chromium(tmp_path, url, "--dump-dom", *args)
    m = re.search(r"<body([^>]*)>", res.stdout)
    assert m, f"no DOM from Chromium: {res.stderr[-2000:]}"
    return dict(re.findall(r'([\w-]+)="([^"]*)"', m.group(1)))


def _page_requests(netlog) -> list:
    """URLs the page asked for (Chromium's own requests have no page initiator)."""
    log = json.loads(netlog.read_text())
    names = {v: k for k, v in log["constants"]["logEventTypes"].items()}
    return [e["params"].get("url") for e in log["events"] if names.get(e["type"]) == "URL_REQUEST_START_JOB"
            and e.get("params", {}).get("initiator", "not an origin") != "not an origin"]


@pytest.fixture(scope="module")
def page(run_dir, tmp_path_factory):
    return write_viewer(run_dir[0], tmp_path_factory.mktemp("page") / "view.html")


@needs_browser
def test_it_renders_in_chromium_and_another_frame_is_another_picture(page, tmp_path):
    first = _screenshot(tmp_path, f"{page.as_uri()}?frame=1", "first.png")
    last = _screenshot(tmp_path, f"{page.as_uri()}?frame={FRAMES - 1}", "last.png")
    h = first.shape[0]
    view = first[int(0.12 * h):int(0.78 * h)]  # the 3-D view, between the controls and the error curve
    background = np.array([0x1d, 0x20, 0x26])
    drawn = np.abs(view - background).sum(axis=-1) > 40
    assert drawn.mean() > 0.01, "the 3-D view is blank"
    skin = (view[..., 2] > view[..., 0] + 40) & (view[..., 2] > 90)
    assert skin.sum() > 200, "no skin cylinders (blue) in the view"
    changed = np.abs(first - last).sum(axis=-1) > 30
    assert changed.mean() > 0.002, "frame 1 and the last frame look the same"


@needs_browser
def test_the_page_reports_no_error_and_makes_no_request(page, tmp_path):
    netlog = tmp_path / "net.json"
    body = _body(tmp_path, f"{page.as_uri()}?frame=5", f"--log-net-log={netlog}")
    assert body.get("data-status") == "ready", body
    assert "data-error" not in body and "data-csp-violation" not in body, body
    assert body.get("data-frame") == "5"
    assert netlog.is_file() and _page_requests(netlog) == []


@needs_browser
def test_a_request_would_be_caught(page, tmp_path):
    # the checks above are not vacuous: a page that tries to load an image is blocked and says so
    bad = tmp_path / "bad.html"
    # the image goes after the page's script, whose listener reports the violation: an image parsed
    # before the listener exists may fire its event first (seen once on a loaded machine)
    html = page.read_text()
    assert html.count("</body>") == 1
    bad.write_text(html.replace("</body>", '<img alt="" src="http://127.0.0.1:9/x.png"></body>'))
    body = _body(tmp_path, bad.as_uri())
    assert "127.0.0.1:9/x.png" in body.get("data-csp-violation", ""), body
    assert "data-error" in body
