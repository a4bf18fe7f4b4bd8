"""RealSense recordings written by pyrealsense2 itself (its software device and recorder), read back.

The scene is synthetic and known: a wall at 3 m with a box in front of it (1.2 m, moving a pixel a frame),
a corner without depth, recorded as a Z16 depth stream with known intrinsics, depth units and time stamps.
The SDK writes ``.bag`` up to version 2.57 and ``.db3`` from 2.58 on: the test records in whichever format the
installed SDK writes, and reads it back through ``load_point_clouds`` exactly as ``artrack track --points``
does. Skipped where pyrealsense2 (or the libusb-1.0 it loads) is not installed.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

rs = pytest.importorskip("pyrealsense2", reason="pyrealsense2 (artrack[realsense]) is not installed",
                         exc_type=ImportError)

from artrack.errors import PointCloudError  # noqa: E402
from artrack.io.pointclouds import load_point_clouds  # noqa: E402
from artrack.io.realsense import deproject, read_depth_recording  # noqa: E402

W, H = 80, 60
INTR = dict(fx=70.0, fy=72.5, ppx=39.25, ppy=30.5)
STAMPS_MS = [1000.0, 1033.25, 1066.5, 1099.75]


def _scene(t: int) -> np.ndarray:
    d = np.full((H, W), 3000, np.uint16)     # the wall, 3 m in millimetres
    d[20:40, 25 + t:45 + t] = 1200           # the box's face
    d[:5, :7] = 0                             # no depth
    return d


def _record(path, depths, stamps, intr=INTR):
    """Record the depth images (H, W) uint16 millimetres at the time stamps (ms) with the pyrealsense2 SDK."""
    h, w = depths[0].shape
    dev = rs.software_device()
    sensor = dev.add_sensor("Depth")
    i = rs.intrinsics()
    i.width, i.height = w, h
    i.fx, i.fy, i.ppx, i.ppy = intr["fx"], intr["fy"], intr["ppx"], intr["ppy"]
    i.model, i.coeffs = rs.distortion.none, [0.0] * 5
    vs = rs.video_stream()
    vs.type, vs.index, vs.uid, vs.width, vs.height, vs.fps, vs.bpp = rs.stream.depth, 0, 0, w, h, 30, 2
    vs.fmt, vs.intrinsics = rs.format.z16, i
    profile = sensor.add_video_stream(vs)
    sensor.add_read_only_option(rs.option.depth_units, 0.001)
    recorder = rs.recorder(str(path), dev)
    q = rs.frame_queue(len(depths) + 1)
    sensor.open(profile)
    sensor.start(q)
    for t, (d, ms) in enumerate(zip(depths, stamps)):
        f = rs.software_video_frame()
        f.pixels, f.stride, f.bpp = np.ascontiguousarray(d).tobytes(), w * 2, 2
        f.timestamp, f.domain, f.frame_number = ms, rs.timestamp_domain.hardware_clock, t
        f.profile = profile.as_video_stream_profile()
        sensor.on_video_frame(f)
        q.wait_for_frame(5000)
    sensor.stop()
    sensor.close()
    del recorder  # the recording is written out when the recorder goes


@pytest.fixture(scope="module")
def suffix(tmp_path_factory):
    """".bag" where the installed SDK records ROS 1 bags, ".db3" where it records ROS 2 ones."""
    probe = tmp_path_factory.mktemp("probe") / "probe.bag"
    try:
        rs.recorder(str(probe), rs.software_device())
    except RuntimeError as exc:
        assert ".db3" in str(exc)
        return ".db3"
    return ".bag"


def _pinhole(depth, scale):
    """The deprojection written out here (x right, y down, z forward), row-major over the pixels with depth."""
    v, u = np.nonzero(depth)
    z = depth[v, u].astype(np.float64) * scale
    return np.stack([(u - INTR["ppx"]) / INTR["fx"] * z, (v - INTR["ppy"]) / INTR["fy"] * z, z], axis=1)


def test_a_recording_reads_back_as_the_deprojection_of_its_depth(tmp_path, suffix):
    depths = [_scene(t) for t in range(4)]
    f = tmp_path / f"box{suffix}"
    _record(f, depths, STAMPS_MS)
    rec = read_depth_recording(f)
    assert len(rec.depths) == 4 and all(np.array_equal(a, b) for a, b in zip(rec.depths, depths))
    np.testing.assert_array_equal(rec.timestamps_ms, STAMPS_MS)
    assert rec.depth_scale == pytest.approx(0.001, rel=1e-6)      # stored as a float32
    assert rec.intrinsics["model"] == "none" and (rec.intrinsics["width"], rec.intrinsics["height"]) == (W, H)
    for k, v in INTR.items():
        assert rec.intrinsics[k] == np.float32(v)
    seq = load_point_clouds(f)
    assert len(seq) == 4 and seq.meta["camera_centre"] == [0.0, 0.0, 0.0]
    assert seq.frame_time == pytest.approx(0.03325) and seq.meta["timestamps_s"][-1] == pytest.approx(0.09975)
    for t, cloud in enumerate(seq):
        assert len(cloud) == W * H - 35
        np.testing.assert_allclose(cloud, _pinhole(depths[t], rec.depth_scale), rtol=0, atol=1e-12)
    # the SDK's own deprojection of a few pixels agrees (it computes in float32)
    for u, v in ((0, 59), (30, 25), (79, 10)):
        z = depths[0][v, u] * rec.depth_scale
        i = rs.intrinsics()
        i.width, i.height, i.fx, i.fy, i.ppx, i.ppy = W, H, INTR["fx"], INTR["fy"], INTR["ppx"], INTR["ppy"]
        i.model, i.coeffs = rs.distortion.none, [0.0] * 5
        want = rs.rs2_deproject_pixel_to_point(i, [float(u), float(v)], float(z))
        got = deproject(np.where(np.arange(W * H).reshape(H, W) == v * W + u, depths[0], 0), rec.intrinsics,
                        rec.depth_scale)
        np.testing.assert_allclose(got[0], want, rtol=1e-6, atol=1e-6)
    # --crop and the box: the face alone (z < 2 m)
    near = load_point_clouds(f, crop=((-5, -5, 0), (5, 5, 2)))
    assert [len(c) for c in near] == [400] * 4


@pytest.mark.parametrize("model, coeffs", [("brown_conrady", (0.12, -0.05, 0.001, -0.002, 0.01)),
                                           ("inverse_brown_conrady", (-0.08, 0.03, 0.002, 0.001, 0.0))])
def test_distorted_deprojection_is_the_sdks(model, coeffs):
    i = rs.intrinsics()
    i.width, i.height, i.fx, i.fy, i.ppx, i.ppy = W, H, INTR["fx"], INTR["fy"], INTR["ppx"], INTR["ppy"]
    i.model, i.coeffs = getattr(rs.distortion, model), list(coeffs)
    depth = _scene(0)
    got = deproject(depth, dict(INTR, model=model, coeffs=list(coeffs)), 0.001)
    v, u = np.nonzero(depth)
    want = np.array([rs.rs2_deproject_pixel_to_point(i, [float(a), float(b)], float(depth[b, a]) * 0.001)
                     for a, b in zip(u, v)])
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5)  # the SDK computes in float32
    with pytest.raises(PointCloudError, match="'kannala_brandt4' .* cannot be deprojected"):
        deproject(depth, dict(INTR, model="kannala_brandt4", coeffs=list(coeffs)), 0.001, "x.bag (frame 0)")


def test_a_truncated_recording_is_a_clear_error_naming_the_file(tmp_path, suffix):
    f = tmp_path / f"box{suffix}"
    _record(f, [_scene(t) for t in range(3)], STAMPS_MS[:3])
    cut = tmp_path / f"cut{suffix}"
    cut.write_bytes(f.read_bytes()[:3000])
    with pytest.raises(PointCloudError, match="not a readable RealSense recording") as err:
        load_point_clouds(cut)
    assert str(cut) in str(err.value)
    with pytest.raises(PointCloudError, match="carries its frames' time stamps"):
        load_point_clouds(f, fps=30)
    r = subprocess.run([sys.executable, "-m", "artrack", "track", "--points", str(cut), "--out",
                        str(tmp_path / "run")], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert "error:" in r.stderr and str(cut) in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "run").exists()


def _person_depths(frames: int, size=(160, 120), f: float = 120.0):
    """A simulated stranger (one camera) seen as depth images (mm) by a pinhole camera at the simulated camera's
    centre, level, looking at the person: the nearest point in each pixel."""
    from artrack.experiments.strangers import simulate_stranger

    s = simulate_stranger(None, frames=frames, cameras=1, points=6000)
    c = np.asarray(s["camera_centre"], float)
    forward = s["clouds"][0].mean(axis=0) - c
    forward[1] = 0.0
    forward /= np.linalg.norm(forward)
    down = np.array([0.0, -1.0, 0.0])
    R = np.stack([np.cross(down, forward), down, forward])  # rows: the camera's x (right), y (down), z (forward)
    w, h = size
    intr = dict(fx=f, fy=f, ppx=w / 2 - 0.5, ppy=h / 2 - 0.5)
    depths = []
    for P in s["clouds"]:
        q = (P - c) @ R.T
        u = np.round(f * q[:, 0] / q[:, 2] + intr["ppx"]).astype(int)
        v = np.round(f * q[:, 1] / q[:, 2] + intr["ppy"]).astype(int)
        ok = (u >= 0) & (u < w) & (v >= 0) & (v < h) & (q[:, 2] > 0)
        d = np.full((h, w), 65535, np.int64)
        np.minimum.at(d, (v[ok], u[ok]), np.round(q[ok, 2] * 1000).astype(np.int64))
        depths.append(np.where(d == 65535, 0, d).astype(np.uint16))
    return depths, intr


@pytest.mark.slow
def test_a_recording_of_a_person_is_tracked_end_to_end(tmp_path, suffix):
    import json

    depths, intr = _person_depths(5)
    f = tmp_path / f"person{suffix}"
    _record(f, depths, [5000.0 + 40.0 * t for t in range(5)], intr)  # 25 Hz
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "artrack", "track", "--points", str(f), "-n", "30", "--max-points",
                        "500", "--out", str(out), "-q"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["frames"] == 5 and m["frame_time"] == pytest.approx(0.04) and m["skin"] == "half"
    assert m["fit_share"] is not None
