"""Recorded point-cloud sequences: ``.npz`` files, folders of ``.ply``/``.npy`` frames, depth images.

Every reader returns a :class:`PointCloudSequence` of frames in metres.

Sources (:func:`load_point_clouds` picks by path):

* a ``.npz`` as ``artrack simulate`` writes it: ``points`` (ΣK_t, 3) float,
  ``counts`` (T,) int (frame t is the next ``counts[t]`` rows), optionally
  ``camera`` (a JSON string of :meth:`StereoCamera.to_dict`), ``truth``
  (T, J, 3) recorded joint positions, ``truth_names``, ``frame_time``;
* a directory of ``.ply`` (ASCII or binary little/big-endian, vertex x y z) or
  ``.npy`` ((K, 3) arrays) files, one a frame, in natural sort order
  (``frame2`` before ``frame10``);
* a directory of 16-bit PNG depth images in millimetres with an
  ``intrinsics.json`` (``fx, fy, cx, cy``, optional ``depth_scale`` metres per
  unit, default 0.001, and optional ``rotation`` (3×3 world-from-camera) and
  ``position`` (3,)); a zero pixel means "no depth". Points come out in the
  camera frame (x right, y down, z forward) unless a pose is given.

Conventions: NaN points (any coordinate NaN) are dropped — stereo pipelines
mark failed pixels so; ±inf is an error. An empty frame is kept: it carries no
evidence (the likelihood of every particle is 0 for it). Wrong shapes,
unreadable files and non-finite values raise :class:`PointCloudError` (a
``ValueError``) naming the file. An optional crop box ``(lo (3,), hi (3,))``
keeps only the points inside it.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from ..errors import PointCloudError
from ._files import atomic_path
from ._npz import read_npy, read_npz
from ._reading import check_regular_file, parse_json, read_input_bytes, read_input_text
from .validate import check_camera_record, check_frame_time, check_intrinsics, parse_ply_header

__all__ = ["PointCloudError", "PointCloudSequence", "load_point_clouds", "save_npz", "pack_frames", "unpack_frames", "read_ply", "write_ply",
           "read_depth_image", "natural_key"]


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
        lo, hi = _crop_box(crop)
        frames = [f[np.all((f >= lo) & (f <= hi), axis=1)] for f in self.frames]
        return PointCloudSequence(frames, self.camera, self.truth, self.truth_names, self.frame_time, self.source,
                                  dict(self.meta))


def natural_key(name: str):
    """Sort key that orders embedded numbers by value (``f2`` < ``f10``)."""
    return [int(p) if p.isdigit() else p.lower() for p in re.split(r"(\d+)", str(name))]


def _crop_box(crop):
    try:
        lo = np.asarray(crop[0], float).reshape(3)
        hi = np.asarray(crop[1], float).reshape(3)
    except (TypeError, ValueError, IndexError):
        raise PointCloudError(f"crop must be (lo (3,), hi (3,)), got {crop!r}") from None
    if np.any(lo > hi):
        raise PointCloudError(f"crop box lower corner {lo} is above its upper corner {hi}")
    return lo, hi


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


# --------------------------------------------------------------------------- PLY
def read_ply(path) -> np.ndarray:
    """The vertices (K, 3) of a PLY file (ASCII or binary), metres as stored."""
    path = Path(path)
    try:  # a regular file only, never blocking, at most POINTS_MAX_BYTES (artrack.io._reading)
        raw = read_input_bytes(path, "points", error=PointCloudError)
    except OSError as exc:
        raise PointCloudError(f"{path}: cannot read ({exc.strerror or exc})") from None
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
def load_point_clouds(path, crop=None, frame_time: float = 1.0 / 30.0) -> PointCloudSequence:
    """Read a point-cloud sequence (``.npz``, or a folder of ``.ply``/``.npy``/``.png`` frames).

    ``crop`` ``(lo (3,), hi (3,))`` metres keeps the points inside the box.
    ``frame_time`` applies to folders (an ``.npz`` carries its own).
    """
    path = Path(path)
    if not path.exists():
        raise PointCloudError(f"{path}: no such file or directory")
    if not path.is_dir():
        check_regular_file(path, "points", PointCloudError)  # a device, a FIFO or a socket: refused, named
    if path.is_file():
        if path.suffix.lower() == ".npz":
            seq = _load_npz(path)
        elif path.suffix.lower() in (".ply", ".npy"):
            seq = PointCloudSequence([_read_frame(path)], frame_time=frame_time, source=str(path))
        else:
            raise PointCloudError(f"{path}: unknown point-cloud file type {path.suffix!r} "
                                  "(expected .npz, .ply, .npy or a folder)")
    else:
        files = sorted((p for p in path.iterdir() if p.suffix.lower() in (".ply", ".npy", ".png")),
                       key=lambda p: natural_key(p.name))
        for p in files:  # a frame that is a FIFO or a link to a device is refused, not skipped nor read
            check_regular_file(p, "points", PointCloudError)
        by = {ext: [p for p in files if p.suffix.lower() == ext] for ext in (".ply", ".npy", ".png")}
        kinds = [e for e, v in by.items() if v]
        if not kinds:
            raise PointCloudError(f"{path}: the folder holds no .ply, .npy or .png frames")
        if len(kinds) > 1:
            raise PointCloudError(f"{path}: the folder mixes frame types {kinds}; keep one")
        ext = kinds[0]
        if ext == ".png":
            intr_path = path / "intrinsics.json"
            if not intr_path.exists():
                raise PointCloudError(f"{path}: depth images need an intrinsics.json beside them")
            intr = _read_intrinsics(intr_path)
            frames = [_clean(read_depth_image(p, intr), str(p)) for p in by[ext]]
        else:
            frames = [_read_frame(p) for p in by[ext]]
        seq = PointCloudSequence(frames, frame_time=frame_time, source=str(path))
    return seq.cropped(crop) if crop is not None else seq


def _read_frame(p: Path) -> np.ndarray:
    if p.suffix.lower() == ".ply":
        return read_ply(p)
    return _clean(read_npy(p, PointCloudError), str(p))
