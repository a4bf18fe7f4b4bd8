"""Checks of the point-cloud inputs at the boundary, before any work: what a hostile or careless file may hold.

:mod:`artrack.io.pointclouds` calls these on everything it reads; each raises
:class:`~artrack.errors.PointCloudError` naming the file (and the key, line or
frame). The rules:

* ``frame_time``: one finite number of seconds in ``(0, 3600]`` — a 0-d array
  or a Python number, not a list, not a boolean.
* A camera record (the ``camera`` of a ``.npz``): a JSON object; its
  ``position`` (and ``centre``), when present, 3 finite numbers — a NaN camera
  would silently put every point on its hidden side; ``rotation``, when
  present, a 3×3 proper rotation (orthonormal to 1e-4, determinant +1).
* ``intrinsics.json``: a JSON object with ``fx, fy > 0`` and finite ``cx, cy``
  (numbers, not booleans or strings), an optional ``depth_scale`` in
  ``(0, 1]`` metres a unit (0.001 for millimetres; anything above a metre a
  unit is a mistake), and the optional pose (``rotation``, ``position``) as
  above.
* A PLY header (:func:`parse_ply_header`): ``ply`` magic, one ``format`` line,
  ``element NAME COUNT`` lines with a non-negative integer count,
  ``property TYPE NAME`` / ``property list TYPE TYPE NAME`` lines after an
  element, ``end_header``; errors name the file and the header line.

NaN *points* in a cloud are not checked here: they keep the documented
fallback of being dropped (stereo pipelines mark failed pixels so).
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from ..errors import PointCloudError

__all__ = ["check_frame_time", "check_camera_record", "check_intrinsics", "check_rotation", "check_position",
           "parse_ply_header", "PLY_TYPES", "MAX_FRAME_TIME"]

#: The longest frame time accepted, seconds (an hour between frames is already no video).
MAX_FRAME_TIME = 3600.0
#: Tolerance on ``RᵀR = I`` for a rotation read from a file (JSON written with ~6 digits passes).
ROTATION_TOL = 1e-4

PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
             "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
             "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}


def _is_number(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))


def check_frame_time(value, where: str) -> float:
    """``value`` as a float of seconds, or :class:`PointCloudError` naming ``where``."""
    if isinstance(value, np.ndarray):
        if value.shape != () or value.dtype.kind not in "iuf":
            raise PointCloudError(f"{where}: 'frame_time' must be one number of seconds, got an array of shape "
                                  f"{value.shape}, dtype {value.dtype}")
        value = value.item()
    if not _is_number(value):
        raise PointCloudError(f"{where}: 'frame_time' must be a number of seconds, got {value!r}")
    value = float(value)
    if not (math.isfinite(value) and 0 < value <= MAX_FRAME_TIME):
        raise PointCloudError(f"{where}: 'frame_time' must be in (0, {MAX_FRAME_TIME:g}] seconds, got {value!r}")
    return value


def check_position(value, where: str, key: str = "position") -> np.ndarray:
    """(3,) finite float array from a JSON list, or :class:`PointCloudError`."""
    try:
        obj = np.asarray(value, dtype=object) if isinstance(value, (list, tuple, np.ndarray)) else None
    except ValueError:  # ragged nesting
        obj = None
    if obj is None or obj.shape != (3,) or not all(_is_number(v) for v in obj):
        raise PointCloudError(f"{where}: {key!r} must be 3 numbers (metres), got {value!r}")
    p = np.asarray(value, dtype=float).reshape(3)
    if not np.all(np.isfinite(p)):
        raise PointCloudError(f"{where}: {key!r} must be finite, got {p.tolist()} (a camera without a position "
                              "cannot be used)")
    return p


def check_rotation(value, where: str, key: str = "rotation") -> np.ndarray:
    """(3, 3) proper rotation from a JSON nested list, or :class:`PointCloudError`."""
    try:
        obj = np.asarray(value, dtype=object)
    except ValueError:
        obj = None
    if obj is None or obj.shape not in ((3, 3), (9,)) or not all(_is_number(v) for v in obj.reshape(-1)):
        raise PointCloudError(f"{where}: {key!r} must be a 3×3 matrix of numbers, got {value!r}")
    R = obj.astype(float).reshape(3, 3)
    if not np.all(np.isfinite(R)):
        raise PointCloudError(f"{where}: {key!r} holds non-finite values")
    err = float(np.abs(R.T @ R - np.eye(3)).max())
    if err > ROTATION_TOL or np.linalg.det(R) < 0:
        raise PointCloudError(f"{where}: {key!r} is not a rotation (|RᵀR − I| = {err:.3g}, det "
                              f"{np.linalg.det(R):.3g}; need orthonormal with det +1)")
    return R


def check_camera_record(camera, where: str) -> dict:
    """A camera record read from a file: a dict whose pose, if any, is finite (see the module docstring)."""
    if not isinstance(camera, dict):
        raise PointCloudError(f"{where}: 'camera' must be a JSON object, got {type(camera).__name__}")
    for key in ("position", "centre"):
        if key in camera:
            check_position(camera[key], f"{where}: camera", key)
    if "rotation" in camera:
        check_rotation(camera["rotation"], f"{where}: camera")
    return camera


def check_intrinsics(d, where: str) -> dict:
    """A depth camera's ``intrinsics.json`` content (see the module docstring); returns it with floats."""
    if not isinstance(d, dict):
        raise PointCloudError(f"{where}: intrinsics must be a JSON object with fx, fy, cx, cy, got "
                              f"{type(d).__name__}")
    missing = [k for k in ("fx", "fy", "cx", "cy") if k not in d]
    if missing:
        raise PointCloudError(f"{where}: intrinsics lack {missing}")
    out = dict(d)
    for k in ("fx", "fy", "cx", "cy", "depth_scale"):
        if k not in d:
            continue
        v = d[k]
        if not _is_number(v) or not math.isfinite(float(v)):
            raise PointCloudError(f"{where}: intrinsics {k!r} must be a finite number, got {v!r}")
        out[k] = float(v)
    for k in ("fx", "fy"):
        if not out[k] > 0:
            raise PointCloudError(f"{where}: intrinsics {k!r} must be positive (pixels), got {out[k]!r}")
    if "depth_scale" in out and not 0 < out["depth_scale"] <= 1.0:
        raise PointCloudError(f"{where}: intrinsics 'depth_scale' must be in (0, 1] metres a depth unit "
                              f"(0.001 for millimetres), got {out['depth_scale']!r}")
    if "rotation" in d:
        out["rotation"] = check_rotation(d["rotation"], f"{where}: intrinsics").tolist()
    if "position" in d:
        out["position"] = check_position(d["position"], f"{where}: intrinsics").tolist()
    return out


def parse_ply_header(raw: bytes, where: str):
    """``(format, elements, body)`` of a PLY file's bytes.

    ``elements`` is a list of ``(name, count, properties)`` with ``properties``
    a list of ``(name, numpy type code or None for a list property)``;
    ``body`` the bytes after ``end_header``. Errors name ``where`` and the line.
    """
    if not raw.startswith(b"ply"):
        raise PointCloudError(f"{where}: not a PLY file (no 'ply' magic)")
    end = raw.find(b"end_header")
    if end < 0:
        raise PointCloudError(f"{where}: not a PLY file (no 'end_header')")
    nl = raw.find(b"\n", end)
    body = raw[nl + 1:] if nl >= 0 else b""
    lines = raw[:end].decode("ascii", "replace").splitlines()
    fmt, elements = None, []
    for lineno, line in enumerate(lines[1:], start=2):
        tok = line.split()
        if not tok or tok[0] in ("comment", "obj_info"):
            continue
        if tok[0] == "format":
            if len(tok) != 3 or fmt is not None:
                raise PointCloudError(f"{where}:{lineno}: bad or repeated PLY format line {line!r}")
            fmt = tok[1]
        elif tok[0] == "element":
            if len(tok) != 3:
                raise PointCloudError(f"{where}:{lineno}: PLY element lines are 'element NAME COUNT', got {line!r}")
            try:
                count = int(tok[2])
            except ValueError:
                raise PointCloudError(f"{where}:{lineno}: PLY element count must be an integer, got "
                                      f"{tok[2]!r}") from None
            if count < 0:
                raise PointCloudError(f"{where}:{lineno}: PLY element count must be non-negative, got {count}")
            elements.append((tok[1], count, []))
        elif tok[0] == "property":
            if not elements:
                raise PointCloudError(f"{where}:{lineno}: PLY property before any element: {line!r}")
            if len(tok) == 5 and tok[1] == "list" and tok[2] in PLY_TYPES and tok[3] in PLY_TYPES:
                elements[-1][2].append((tok[4], None))
            elif len(tok) == 3 and tok[1] in PLY_TYPES:
                elements[-1][2].append((tok[2], PLY_TYPES[tok[1]]))
            else:
                raise PointCloudError(f"{where}:{lineno}: unsupported PLY property line {line!r} (expected "
                                      "'property TYPE NAME' or 'property list TYPE TYPE NAME')")
        else:
            raise PointCloudError(f"{where}:{lineno}: unknown PLY header line {line!r}")
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise PointCloudError(f"{where}: unsupported PLY format {fmt!r}")
    return fmt, elements, body
