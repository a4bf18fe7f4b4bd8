"""Intel RealSense recordings read through ``pyrealsense2`` (the optional extra ``artrack[realsense]``).

The RealSense SDK records a camera's streams as a ROS bag: ``.bag`` (ROS 1,
what the SDK wrote up to version 2.57 and still reads) or ``.db3`` (ROS 2, what
its recorder writes from 2.58 on). :func:`read_depth_recording` plays one back
through the SDK itself (``rs.context().load_device``, not in real time: every
frame is delivered) and keeps, of the depth stream (``Z16``):

* every frame's depth image (H, W) ``uint16`` and its time stamp (ms, the
  device's clock), in the order recorded;
* the stream's intrinsics (``fx, fy, ppx, ppy``, the distortion model and its
  coefficients) and the depth sensor's depth scale (metres a unit).

:func:`deproject` turns a depth image into points in the **camera frame**
(x right, y down, z forward; metres), as ``rs2_deproject_pixel_to_point``
does: ``x = (u - ppx) / fx · z`` and ``y = (v - ppy) / fy · z`` for the
models without distortion (``none``, or any model whose coefficients are all
0, as a D400's depth stream reports), and the SDK's ten undistortion
iterations for ``brown_conrady`` and ``inverse_brown_conrady``; a pixel of 0
has no depth and gives no point. Other models (``modified_brown_conrady``,
which cannot be deprojected, ``ftheta``, ``kannala_brandt4``: fisheye streams,
not depth) are refused by name.

Every failure names the file: a recording the SDK cannot open (truncated,
corrupt, not a recording), one without a depth stream, and a missing
``pyrealsense2`` (with the command that installs it) are each a
:class:`~artrack.errors.PointCloudError`.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import PointCloudError
from ._reading import check_regular_file

__all__ = ["RECORDING_SUFFIXES", "DepthRecording", "read_depth_recording", "deproject", "DEPROJECTED_MODELS"]

#: the file types of a RealSense recording: ROS 1 bags (SDK ≤ 2.57) and ROS 2 bags (SDK ≥ 2.58)
RECORDING_SUFFIXES = (".bag", ".db3")
#: the distortion models :func:`deproject` handles (any model whose coefficients are all zero, too)
DEPROJECTED_MODELS = ("none", "brown_conrady", "inverse_brown_conrady")
#: seconds a playback may go without delivering a frame before it is taken as stuck
_STALL_SECONDS = 60.0


@dataclass(frozen=True, eq=False)
class DepthRecording:
    """The depth stream of a RealSense recording.

    Attributes
    ----------
    depths : list of (H, W) uint16 depth images (0: no depth)
    timestamps_ms : (T,) float — each frame's time stamp, milliseconds (the device's clock)
    intrinsics : dict — ``width, height, fx, fy, ppx, ppy`` (pixels), ``model`` (the distortion model's
        name) and ``coeffs`` (5 floats)
    depth_scale : float — metres a depth unit (0.001 for millimetres)
    fps : int — the stream's nominal frame rate
    source : str — the file
    """

    depths: list
    timestamps_ms: np.ndarray
    intrinsics: dict
    depth_scale: float
    fps: int
    source: str


def _rs(path):
    try:
        import pyrealsense2 as rs
    except ImportError as exc:
        raise PointCloudError(f"{path}: reading a RealSense recording needs pyrealsense2 (pip install "
                              f"'artrack[realsense]'; it also needs the libusb-1.0 system library): {exc}") from None
    return rs


def _intrinsics(rs, profile) -> dict:
    i = profile.as_video_stream_profile().get_intrinsics()
    model = str(i.model).split(".")[-1]
    return {"width": int(i.width), "height": int(i.height), "fx": float(i.fx), "fy": float(i.fy),
            "ppx": float(i.ppx), "ppy": float(i.ppy), "model": model, "coeffs": [float(c) for c in i.coeffs]}


def read_depth_recording(path) -> DepthRecording:
    """Play back the RealSense recording ``path`` (``.bag`` or ``.db3``) and keep its depth stream."""
    path = Path(path)
    try:
        check_regular_file(path, "points", PointCloudError)  # a FIFO or a device is refused before the SDK opens it
    except OSError as exc:
        raise PointCloudError(f"{path}: cannot read ({exc.strerror or exc})") from None
    rs = _rs(path)
    try:
        device = rs.context().load_device(str(path))
    except RuntimeError as exc:
        raise PointCloudError(f"{path}: not a readable RealSense recording (truncated or corrupt file?): "
                              f"{exc}") from None
    playback = device.as_playback()
    playback.set_real_time(False)  # every frame, as fast as it is taken, none dropped
    sensor, profile = None, None
    for s in device.query_sensors():
        for p in s.get_stream_profiles():
            if p.stream_type() == rs.stream.depth and p.format() == rs.format.z16:
                sensor, profile = s, p
                break
        if profile is not None:
            break
    if profile is None:
        raise PointCloudError(f"{path}: the RealSense recording has no depth stream (Z16)")
    try:
        scale = float(sensor.as_depth_sensor().get_depth_scale())
    except RuntimeError as exc:
        raise PointCloudError(f"{path}: the RealSense recording does not give its depth scale ({exc})") from None
    if not (np.isfinite(scale) and 0 < scale <= 1):
        raise PointCloudError(f"{path}: depth scale {scale!r} metres a unit is not in (0, 1]")
    intr = _intrinsics(rs, profile)
    frames, stamps, failed = [], [], []
    done = threading.Event()

    def on_status(status):
        if status == rs.playback_status.stopped:
            done.set()

    def on_frame(frame):
        try:  # runs on the SDK's thread: an exception here would be lost; kept for the caller
            img = np.asanyarray(frame.get_data())
            frames.append(np.array(img, dtype=np.uint16, copy=True))
            stamps.append(float(frame.get_timestamp()))
        except Exception as exc:  # noqa: BLE001
            failed.append(exc)

    playback.set_status_changed_callback(on_status)
    try:
        sensor.open(profile)
        sensor.start(on_frame)
        seen, last = -1, time.monotonic()
        while not done.wait(0.2):
            if len(frames) != seen:
                seen, last = len(frames), time.monotonic()
            elif time.monotonic() - last > _STALL_SECONDS:
                raise PointCloudError(f"{path}: the RealSense playback delivered no frame for "
                                      f"{_STALL_SECONDS:.0f} s (corrupt recording?)")
        sensor.stop()
        sensor.close()
    except RuntimeError as exc:
        raise PointCloudError(f"{path}: the RealSense recording cannot be played back: {exc}") from None
    if failed:
        raise PointCloudError(f"{path}: a depth frame cannot be read ({failed[0]})")
    for t, img in enumerate(frames):
        if img.shape != (intr["height"], intr["width"]):
            raise PointCloudError(f"{path}: depth frame {t} is {img.shape[::-1]} pixels, its stream's intrinsics "
                                  f"say {intr['width']} x {intr['height']}")
    return DepthRecording(frames, np.array(stamps, dtype=np.float64), intr, scale, int(profile.fps()), str(path))


def deproject(depth, intrinsics: dict, depth_scale: float, where: str = "depth image") -> np.ndarray:
    """The points (K, 3) of a depth image (H, W) in the camera frame, metres, as the RealSense SDK deprojects.

    ``intrinsics`` as :attr:`DepthRecording.intrinsics`; ``depth_scale`` metres a unit. Pixels of 0 give no
    point; points come in row-major pixel order.
    """
    img = np.asarray(depth)
    if img.ndim != 2:
        raise PointCloudError(f"{where}: a depth image is (H, W), got shape {img.shape}")
    v, u = np.nonzero(img)
    z = img[v, u].astype(np.float64) * float(depth_scale)
    x = (u - intrinsics["ppx"]) / intrinsics["fx"]
    y = (v - intrinsics["ppy"]) / intrinsics["fy"]
    model = intrinsics.get("model", "none")
    c = [float(k) for k in intrinsics.get("coeffs", [0.0] * 5)] + [0.0] * 5
    if model != "none" and any(c[:5]):
        if model not in DEPROJECTED_MODELS:
            raise PointCloudError(f"{where}: the distortion model {model!r} with coefficients {c[:5]} cannot be "
                                  f"deprojected here (handled: {', '.join(DEPROJECTED_MODELS)})")
        x0, y0 = x, y
        for _ in range(10):  # the SDK's undistortion: ten fixed-point iterations
            r2 = x * x + y * y
            icdist = 1.0 / (1.0 + ((c[4] * r2 + c[1]) * r2 + c[0]) * r2)
            xq, yq = (x / icdist, y / icdist) if model == "inverse_brown_conrady" else (x, y)
            dx = 2 * c[2] * xq * yq + c[3] * (r2 + 2 * xq * xq)
            dy = 2 * c[3] * xq * yq + c[2] * (r2 + 2 * yq * yq)
            x, y = (x0 - dx) * icdist, (y0 - dy) * icdist
    return np.stack([x * z, y * z, z], axis=1)
