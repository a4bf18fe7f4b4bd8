"""Recorded point-cloud sequences: ``.npz`` files, folders of ``.ply``/``.npy``/``.pcd`` frames, depth images,
RealSense recordings.

Every reader returns a :class:`PointCloudSequence` of frames in metres.

Sources (:func:`load_point_clouds` picks by path):

* a ``.npz`` as ``artrack simulate`` writes it: ``points`` (ΣK_t, 3) float,
  ``counts`` (T,) int (frame t is the next ``counts[t]`` rows), optionally
  ``camera`` (a JSON string of :meth:`StereoCamera.to_dict`), ``truth``
  (T, J, 3) recorded joint positions, ``truth_names``, ``frame_time``;
* a directory of ``.ply`` (ASCII or binary little/big-endian, vertex x y z),
  ``.npy`` ((K, 3) arrays) or ``.pcd`` (the Point Cloud Library's format,
  ASCII, binary or binary_compressed, fields x y z: :mod:`artrack.io.pcd`)
  files, one a frame, in natural sort order (``frame2`` before ``frame10``);
  one such file is a sequence of one frame;
* a directory of 16-bit PNG depth images in millimetres with an
  ``intrinsics.json`` (``fx, fy, cx, cy``, optional ``depth_scale`` metres per
  unit, default 0.001, and optional ``rotation`` (3×3 world-from-camera) and
  ``position`` (3,)); a zero pixel means "no depth". Points come out in the
  camera frame (x right, y down, z forward) unless a pose is given;
* an Intel RealSense recording, ``.bag`` or ``.db3``, through ``pyrealsense2``
  (the optional extra ``artrack[realsense]``; :mod:`artrack.io.realsense`): its
  depth stream deprojected with the stream's intrinsics and the sensor's depth
  scale, in the camera frame (x right, y down, z forward; the camera centre,
  the origin, is recorded as ``meta["camera_centre"]``), the frame time the
  median step of its time stamps (``meta["timestamps_s"]``: every frame's,
  from the first).

Frame times: an ``.npz`` carries its ``frame_time`` and a RealSense recording
its time stamps; files and folders without time stamps are taken at
``frame_time`` (default 1/30 s), or at ``fps`` frames a second when given
(``artrack track --fps``), which also overrides an ``.npz``'s declared
``frame_time``. A recording's measured time stamps are never overridden:
``fps`` with one is an error.

Conventions: NaN points (any coordinate NaN) are dropped — stereo pipelines
mark failed pixels so; ±inf is an error. An empty frame is kept: it carries no
evidence (the likelihood of every particle is 0 for it). Wrong shapes,
unreadable files and non-finite values raise :class:`PointCloudError` (a
``ValueError``) naming the file. An optional crop box ``(lo (3,), hi (3,))``
metres in the input frame (``artrack track --crop``) keeps only the points
inside it (bounds included); it is applied to every frame as it is read,
before anything else sees the points.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from ..errors import PointCloudError, short
from ._files import atomic_path
from ._npz import read_npy, read_npz
from ._reading import check_regular_file, parse_json, read_input_bytes, read_input_text
from .pcd import parse_pcd, write_pcd
from .validate import check_camera_record, check_frame_time, check_intrinsics, parse_ply_header

__all__ = ["PointCloudError", "PointCloudSequence", "load_point_clouds", "save_npz", "pack_frames", "unpack_frames", "read_ply", "write_ply",
           "read_depth_image", "natural_key", "read_pcd", "write_pcd", "read_frame", "crop_box", "crop_points",
           "frame_time_of", "frame_files", "FRAME_SUFFIXES"]

#: the files a folder of frames may hold, one a frame (depth PNGs need an ``intrinsics.json`` beside them)
FRAME_SUFFIXES = (".ply", ".npy", ".pcd", ".png")


@dataclass(eq=False)
class PointCloudSequence:
    """A sequence of point clouds.

    Attributes
    ----------
    frames : list of (K_t, 3) float64 arrays, metres
    camera : dict or None — the camera's parameters as :meth:`artrack.simulation.sensor.StereoCamera.to_dict`
        gives them (kept as plain data so that ``io`` does not depend on the
        sensor model; rebuild with ``StereoCamera.from_dict``)
    truth : (T, J, 3) recorded joint positions, metres, or None
    truth_names : tuple of str or None — the joint each truth column stands for
    frame_time : float, seconds
    source : str or None
    """

    frames: list
    camera: object = None
    truth: np.ndarray | None = None
    truth_names: tuple | None = None
    frame_time: float = 1.0 / 30.0
    source: str | None = None
    meta: dict = field(default_factory=dict)

    def __len__(self):
        return len(self.frames)

    def __getitem__(self, t):
        return self.frames[t]

    def __iter__(self):
        return iter(self.frames)

    @property
    def camera_centre(self):
        """(3,) camera centre in world coordinates, metres, or None."""
        if not self.camera or "position" not in self.camera:
            return None
        return np.asarray(self.camera["position"], float).reshape(3)

    @property
    def counts(self) -> np.ndarray:
        return np.array([len(f) for f in self.frames], dtype=np.int64)

    def cropped(self, crop) -> PointCloudSequence:
        """The sequence with only the points inside the box ``crop`` ``(lo (3,), hi (3,))`` metres."""
        lo, hi = crop_box(crop)
        frames = [crop_points(f, (lo, hi)) for f in self.frames]
        return PointCloudSequence(frames, self.camera, self.truth, self.truth_names, self.frame_time, self.source,
                                  dict(self.meta))


def natural_key(name: str):
    """Sort key that orders embedded numbers by value (``f2`` < ``f10``)."""
    return [int(p) if p.isdigit() else p.lower() for p in re.split(r"(\d+)", str(name))]


def crop_box(crop) -> tuple[np.ndarray, np.ndarray]:
    """``(lo (3,), hi (3,))`` float metres of a crop box given as two corners; :class:`PointCloudError` for
    anything else, a NaN corner or a lower corner above the upper one."""
    try:
        lo = np.asarray(crop[0], float).reshape(3)
        hi = np.asarray(crop[1], float).reshape(3)
    except (TypeError, ValueError, IndexError):
        raise PointCloudError(f"crop must be (lo (3,), hi (3,)), got {short(crop)}") from None
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
        raise PointCloudError(f"crop box corners must be numbers, got {lo} and {hi}")
    if np.any(lo > hi):
        raise PointCloudError(f"crop box lower corner {lo} is above its upper corner {hi}")
    return lo, hi


def crop_points(points: np.ndarray, crop) -> np.ndarray:
    """The rows of ``points`` (K, 3) inside the box ``crop`` (bounds included); all of them for ``None``."""
    if crop is None:
        return points
    lo, hi = crop_box(crop)
    return points[np.all((points >= lo) & (points <= hi), axis=1)]


def frame_time_of(fps, frame_time: float = 1.0 / 30.0) -> float:
    """Seconds a frame: ``1 / fps`` when ``fps`` (frames a second) is given, else ``frame_time``."""
    if fps is None:
        return float(frame_time)
    try:
        f = float(fps)
    except (TypeError, ValueError):
        raise PointCloudError(f"fps must be a number of frames a second, got {short(fps)}") from None
    if not (np.isfinite(f) and f > 0):
        raise PointCloudError(f"fps must be a positive number of frames a second, got {short(fps)}")
    return check_frame_time(1.0 / f, "fps")


def _clean(arr, where: str) -> np.ndarray:
    """Validate one frame: (K, 3) numeric, NaN rows dropped, inf rejected."""
    a = np.asarray(arr)
    if a.ndim == 1 and a.size == 0:
        a = a.reshape(0, 3)
    if a.ndim != 2 or a.shape[1] != 3:
        raise PointCloudError(f"{where}: points must have shape (K, 3), got {a.shape}")
    if a.dtype.kind not in "iuf":
        raise PointCloudError(f"{where}: points must be numbers, got dtype {a.dtype}")
    a = a.astype(np.float64)
    a = a[~np.any(np.isnan(a), axis=1)]
    if not np.all(np.isfinite(a)):
        raise PointCloudError(f"{where}: points contain infinite values")
    return a


def _points_file_bytes(path: Path) -> bytes:
    """A cloud file's bytes: a regular file only, never blocking, at most POINTS_MAX_BYTES (:mod:`._reading`)."""
    try:
        return read_input_bytes(path, "points", error=PointCloudError)
    except OSError as exc:
        raise PointCloudError(f"{path}: cannot read ({exc.strerror or exc})") from None


# --------------------------------------------------------------------------- PLY
def read_ply(path) -> np.ndarray:
    """The vertices (K, 3) of a PLY file (ASCII or binary), metres as stored."""
    path = Path(path)
    raw = _points_file_bytes(path)
    fmt, elements, body = parse_ply_header(raw, str(path))
    if not elements or elements[0][0] != "vertex":
        raise PointCloudError(f"{path}: the first PLY element must be 'vertex'")
    _, n, props = elements[0]
    names = [p[0] for p in props]
    if not {"x", "y", "z"} <= set(names) or any(t is None for _, t in props):
        raise PointCloudError(f"{path}: PLY vertices need scalar x, y, z properties")
    cols = [names.index(c) for c in "xyz"]
    try:
        if fmt == "ascii":
            rows = body.decode("ascii").split("\n", n)[:n]
            if len(rows) < n or (n and not rows[-1].strip()):
                raise PointCloudError(f"{path}: PLY body holds fewer than the {n} vertices its header declares")
            data = np.array([r.split()[:len(props)] for r in rows], dtype=float).reshape(n, len(props))
        else:
            order = "<" if fmt == "binary_little_endian" else ">"
            dt = np.dtype([(nm, order + t) for nm, t in props])
            if len(body) < n * dt.itemsize:
                raise PointCloudError(f"{path}: PLY body holds fewer than the {n} vertices its header declares")
            rec = np.frombuffer(body, dtype=dt, count=n)
            data = np.stack([rec[nm].astype(float) for nm in names], axis=1).reshape(n, len(props))
    except PointCloudError:
        raise
    except ValueError as exc:
        raise PointCloudError(f"{path}: malformed PLY vertex data ({exc})") from None
    return _clean(data[:, cols], str(path))


def write_ply(path, points, binary: bool = True) -> None:
    """Write points (K, 3) as a PLY of float vertices."""
    P = np.asarray(points, dtype="<f4").reshape(-1, 3)
    head = (f"ply\nformat {'binary_little_endian' if binary else 'ascii'} 1.0\nelement vertex {len(P)}\n"
            "property float x\nproperty float y\nproperty float z\nend_header\n")
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(head.encode("ascii"))
        if binary:
            fh.write(P.tobytes())
        else:
            fh.write("".join(f"{x:.7g} {y:.7g} {z:.7g}\n" for x, y, z in P).encode("ascii"))


# --------------------------------------------------------------------------- PCD
def read_pcd(path) -> np.ndarray:
    """The points (K, 3) of a PCD file (ASCII, binary or binary_compressed; :mod:`artrack.io.pcd`), NaNs dropped."""
    path = Path(path)
    raw = _points_file_bytes(path)
    return _clean(parse_pcd(raw, str(path)), str(path))


# --------------------------------------------------------------------------- depth images
def _read_intrinsics(path: Path) -> dict:
    try:  # a regular file only, never blocking, at most INTRINSICS_MAX_BYTES, nested at most MAX_NESTING deep
        text = read_input_text(path, "intrinsics", error=PointCloudError)
    except OSError as exc:
        raise PointCloudError(f"{path}: cannot read ({exc.strerror or exc})") from None
    return check_intrinsics(parse_json(text, path, PointCloudError), str(path))


def read_depth_image(path, intrinsics: dict) -> np.ndarray:
    """Back-project a 16-bit depth PNG (millimetres; 0 = no depth) to points (K, 3), metres."""
    import imageio.v3 as iio

    path = Path(path)
    intrinsics = check_intrinsics(intrinsics, "intrinsics")
    try:
        check_regular_file(path, "points", PointCloudError)  # imageio would block on a FIFO
    except OSError as exc:
        raise PointCloudError(f"{path}: cannot read ({exc.strerror or exc})") from None
    try:
        img = np.asarray(iio.imread(path))
    except Exception as exc:  # imageio raises many types for a bad image
        raise PointCloudError(f"{path}: cannot read the depth image ({exc})") from None
    if img.ndim != 2 or img.dtype not in (np.uint16, np.uint8, np.int32, np.uint32):
        raise PointCloudError(f"{path}: depth images must be single-channel 16-bit, got {img.dtype} {img.shape}")
    if img.size and img.min() < 0:
        raise PointCloudError(f"{path}: depth images cannot hold negative depths (min {img.min()})")
    scale = float(intrinsics.get("depth_scale", 0.001))
    v, u = np.nonzero(img)
    z = img[v, u].astype(float) * scale
    x = (u - intrinsics["cx"]) / intrinsics["fx"] * z
    y = (v - intrinsics["cy"]) / intrinsics["fy"] * z
    P = np.stack([x, y, z], axis=1)
    if "rotation" in intrinsics or "position" in intrinsics:
        R = np.asarray(intrinsics.get("rotation", np.eye(3)), float).reshape(3, 3)
        p = np.asarray(intrinsics.get("position", np.zeros(3)), float).reshape(3)
        P = P @ R.T + p
    return P


# --------------------------------------------------------------------------- npz
def pack_frames(frames) -> tuple[np.ndarray, np.ndarray]:
    """A ragged sequence of (K_t, 3) frames as one (ΣK_t, 3) array and its (T,) counts."""
    counts = np.array([len(f) for f in frames], dtype=np.int64)
    pts = np.concatenate([np.asarray(f, float).reshape(-1, 3) for f in frames]) if len(frames) else np.zeros((0, 3))
    return pts, counts


def unpack_frames(points: np.ndarray, counts: np.ndarray) -> list:
    """Inverse of :func:`pack_frames`: the list of T views (K_t, 3) of ``points``.

    Raises ``ValueError`` when ``points`` is not (M, 3) or ``counts`` is not a
    1-D array of non-negative integers summing to M (a file that was cut short
    or mixed up would otherwise shift every later frame silently).
    """
    points = np.asarray(points)
    counts = np.asarray(counts)
    if points.ndim != 2 or points.shape[1] != 3:
        raise PointCloudError(f"points must have shape (M, 3), got {points.shape}")
    if counts.ndim != 1 or not (np.issubdtype(counts.dtype, np.integer) or counts.size == 0):
        raise PointCloudError(f"counts must be a 1-D array of integers, got shape {counts.shape}, dtype {counts.dtype}")
    if np.any(counts < 0) or int(counts.sum()) != len(points):
        raise PointCloudError(f"counts must be non-negative and sum to the {len(points)} points, "
                         f"got {len(counts)} counts summing to {int(counts.sum())}")
    bounds = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return [points[bounds[t]:bounds[t + 1]] for t in range(len(counts))]


def save_npz(path, frames, camera=None, truth=None, truth_names=None, frame_time: float = 1.0 / 30.0,
             **meta) -> None:
    """Write a point-cloud sequence as ``.npz`` (see the module docstring for the keys)."""
    frames = [_clean(f, f"frame {t}") for t, f in enumerate(frames)]
    pts, counts = pack_frames(frames)
    out = dict(points=pts, counts=counts, frame_time=np.float64(frame_time))
    if camera is not None:
        out["camera"] = np.array(json.dumps(camera.to_dict() if hasattr(camera, "to_dict") else dict(camera)))
    if truth is not None:
        out["truth"] = np.asarray(truth, float)
    if truth_names is not None:
        out["truth_names"] = np.array([str(n) for n in truth_names])
    if meta:
        out["meta"] = np.array(json.dumps(meta))
    # atomic (a killed `artrack simulate` leaves no truncated file), written through a file object so
    # that NumPy does not append '.npz' to the temporary name
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, **out)


def _load_npz(path: Path) -> PointCloudSequence:
    data = read_npz(path, PointCloudError)
    if "points" not in data:
        raise PointCloudError(f"{path}: no 'points' array")
    pts = data["points"]
    if pts.dtype.kind not in "iuf":
        raise PointCloudError(f"{path}: 'points' must be real numbers, got dtype {pts.dtype}")
    counts = data.get("counts", np.array([len(pts)]) if pts.ndim == 2 else np.zeros(0, np.int64))
    try:
        raw = unpack_frames(pts, counts)
    except ValueError as exc:
        raise PointCloudError(f"{path}: {exc}") from None
    frames = [_clean(f, f"{path} (frame {t})") for t, f in enumerate(raw)]
    camera = None
    if "camera" in data:
        try:
            camera = json.loads(_text(data["camera"], path, "camera"))
        except (json.JSONDecodeError, RecursionError) as exc:
            raise PointCloudError(f"{path}: bad 'camera' entry ({exc})") from None
        check_camera_record(camera, str(path))
    truth = data.get("truth")
    if truth is not None and (truth.ndim != 3 or truth.shape[0] != len(frames) or truth.shape[2] != 3
                              or truth.dtype.kind not in "iuf"):
        raise PointCloudError(f"{path}: 'truth' must be numbers of shape ({len(frames)}, J, 3), got "
                              f"{truth.shape} {truth.dtype}")
    if truth is not None and not np.all(np.isfinite(truth)):
        raise PointCloudError(f"{path}: 'truth' holds non-finite joint positions")
    names = None
    if "truth_names" in data:
        tn = data["truth_names"]
        if tn.ndim != 1 or tn.dtype.kind != "U" or (truth is not None and len(tn) != truth.shape[1]):
            raise PointCloudError(f"{path}: 'truth_names' must be one string a truth column, got {tn.shape} "
                                  f"{tn.dtype}")
        names = tuple(str(n) for n in tn)
    ft = check_frame_time(data["frame_time"], str(path)) if "frame_time" in data else 1.0 / 30.0
    meta = {}
    if "meta" in data:
        try:
            meta = json.loads(_text(data["meta"], path, "meta"))
        except (json.JSONDecodeError, RecursionError) as exc:
            raise PointCloudError(f"{path}: bad 'meta' entry ({exc})") from None
        if not isinstance(meta, dict):
            raise PointCloudError(f"{path}: 'meta' must be a JSON object")
    return PointCloudSequence(frames, camera, truth, names, ft, str(path), meta)


def _text(arr: np.ndarray, path, key: str) -> str:
    if arr.shape != () or arr.dtype.kind != "U":
        raise PointCloudError(f"{path}: {key!r} must be one string (JSON), got shape {arr.shape}, dtype {arr.dtype}")
    return str(arr)


# --------------------------------------------------------------------------- entry point
def load_point_clouds(path, crop=None, frame_time: float = 1.0 / 30.0, *, fps: float | None = None
                      ) -> PointCloudSequence:
    """Read a point-cloud sequence: an ``.npz``, a RealSense ``.bag``/``.db3``, one ``.ply``/``.npy``/``.pcd``
    file, or a folder of ``.ply``/``.npy``/``.pcd``/``.png`` frames (see the module docstring).

    ``crop`` ``(lo (3,), hi (3,))`` metres keeps the points inside the box, frame by frame as they are read.
    ``fps`` (frames a second) or else ``frame_time`` (seconds) is the frame time of files without time
    stamps; ``fps`` also overrides an ``.npz``'s, and is an error with a RealSense recording.
    """
    from .realsense import RECORDING_SUFFIXES

    path = Path(path)
    box = None if crop is None else crop_box(crop)
    step = frame_time_of(fps, frame_time)
    if not path.exists():
        raise PointCloudError(f"{path}: no such file or directory")
    if not path.is_dir():
        check_regular_file(path, "points", PointCloudError)  # a device, a FIFO or a socket: refused, named
    if path.is_file():
        suffix = path.suffix.lower()
        if suffix == ".npz":
            seq = _load_npz(path)
            if fps is not None:
                seq.frame_time = step
            return seq.cropped(box) if box is not None else seq
        if suffix in RECORDING_SUFFIXES:
            if fps is not None:
                raise PointCloudError(f"{path}: a RealSense recording carries its frames' time stamps; --fps (fps) "
                                      "is for files and folders without them")
            return _load_realsense(path, box)
        if suffix in (".ply", ".npy", ".pcd"):
            return PointCloudSequence([read_frame(path, crop=box)], frame_time=step, source=str(path))
        raise PointCloudError(f"{path}: unknown point-cloud file type {short(path.suffix)} (expected .npz, .ply, "
                              ".npy, .pcd, a RealSense .bag or .db3, or a folder of frames)")
    files = frame_files(path)
    kind = files[0].suffix.lower()
    intr = _folder_intrinsics(path) if kind == ".png" else None
    frames = [read_frame(p, intr, crop=box) for p in files]
    return PointCloudSequence(frames, frame_time=step, source=str(path))


def frame_files(folder: Path, files=None) -> list:
    """The frame files of ``folder`` (or the ``files`` given, paths in it), of one type, in natural sort order.

    Files of other types are ignored, as are hidden ones (a writer's temporary ``.frame7.npy``); a frame that is
    a FIFO or a link to a device is refused, not skipped nor read; a folder with no frame, or with frames of two
    types, is an error naming it.
    """
    folder = Path(folder)
    candidates = folder.iterdir() if files is None else files
    found = sorted((p for p in candidates if p.suffix.lower() in FRAME_SUFFIXES and not p.name.startswith(".")),
                   key=lambda p: natural_key(p.name))
    for p in found:
        check_regular_file(p, "points", PointCloudError)
    kinds = sorted({p.suffix.lower() for p in found}, key=FRAME_SUFFIXES.index)
    if not kinds:
        raise PointCloudError(f"{folder}: the folder holds no {', '.join(FRAME_SUFFIXES)} frames")
    if len(kinds) > 1:
        raise PointCloudError(f"{folder}: the folder mixes frame types {kinds}; keep one")
    return found


def _folder_intrinsics(folder: Path) -> dict:
    intr_path = folder / "intrinsics.json"
    if not intr_path.exists():
        raise PointCloudError(f"{folder}: depth images need an intrinsics.json beside them")
    return _read_intrinsics(intr_path)


def read_frame(p, intrinsics: dict | None = None, *, crop=None) -> np.ndarray:
    """One frame file's points (K, 3) metres: ``.ply``, ``.npy``, ``.pcd``, or a depth ``.png`` with the folder's
    ``intrinsics`` (:func:`read_depth_image`); NaN points dropped, then the points outside ``crop`` (if given)."""
    p = Path(p)
    suffix = p.suffix.lower()
    if suffix == ".ply":
        pts = read_ply(p)
    elif suffix == ".pcd":
        pts = read_pcd(p)
    elif suffix == ".png":
        if intrinsics is None:
            raise PointCloudError(f"{p}: a depth image needs the intrinsics.json of its folder")
        pts = _clean(read_depth_image(p, intrinsics), str(p))
    else:
        pts = _clean(read_npy(p, PointCloudError), str(p))
    return crop_points(pts, crop)


def _load_realsense(path: Path, box) -> PointCloudSequence:
    """A RealSense recording's depth stream as clouds in the camera frame (:mod:`artrack.io.realsense`)."""
    from .realsense import deproject, read_depth_recording

    rec = read_depth_recording(path)
    frames = []
    for t in range(len(rec.depths)):
        frames.append(crop_points(deproject(rec.depths[t], rec.intrinsics, rec.depth_scale,
                                            f"{path} (frame {t})"), box))
        rec.depths[t] = None  # the image is no longer needed once deprojected
    stamps = (rec.timestamps_ms - rec.timestamps_ms[0]) / 1e3 if len(rec.timestamps_ms) else rec.timestamps_ms
    steps = np.diff(stamps)
    if len(steps) and np.any(steps <= 0):
        t = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise PointCloudError(f"{path}: the time stamp of depth frame {t} is not after frame {t - 1}'s")
    ft = check_frame_time(float(np.median(steps)) if len(steps) else 1.0 / max(rec.fps, 1), str(path))
    meta = {"camera_centre": [0.0, 0.0, 0.0], "timestamps_s": [float(x) for x in stamps],
            "intrinsics": rec.intrinsics, "depth_scale": rec.depth_scale, "recording": "realsense"}
    return PointCloudSequence(frames, frame_time=ft, source=str(path), meta=meta)
