"""C3D: the biomechanics file of 3-D points, through ezc3d (the optional extra ``artrack[export]``).

The joints are the file's points (``POINT:LABELS``, in the order of ``estimate.npz``'s ``joint_names``), one
C3D frame a run frame at ``POINT:RATE = 1 / frame_time`` Hz, stored as floats (``POINT:SCALE = -1``) in
millimetres (``POINT:UNITS = "mm"``, the convention of C3D files; readers scale by it). No analog channels.
``MANUFACTURER:SOFTWARE`` is ``artrack <version>`` (the mark :func:`artrack.io.outputs.written_by_artrack`
recognises); an ``ARTRACK`` parameter group says the coordinate frame (``FRAME``), the rotation to the
canonical frame where the run has one (``ROTATION``, 9 numbers row by row) and the run folder (``SOURCE``).
The curve per frame is left out (a C3D parameter holds at most 255 values a dimension): the JSON and RRD
exports carry it.

ezc3d is imported only here and only when a C3D is written: :func:`require` says which extra to install.
"""

from __future__ import annotations

import os

import numpy as np

from .._files import atomic_path
from ...errors import ArgumentError
from .track import TAG, Track

__all__ = ["require", "write_c3d", "EXTRA"]

#: the install that brings ezc3d
EXTRA = "pip install 'artrack[export]' (or: pip install ezc3d)"


def require():
    """The ezc3d module, or an :class:`ArgumentError` saying how to install it."""
    try:
        import ezc3d
    except ImportError:
        raise ArgumentError(f"--format c3d needs the ezc3d package, which is not installed: {EXTRA}") from None
    return ezc3d


def _text(s: str) -> str:
    return "".join(c if " " <= c <= "~" else "_" for c in str(s))  # C3D strings are bytes: ASCII only


def write_c3d(track: Track, path) -> None:
    """The C3D of ``track`` (see the module docstring) at ``path``, written atomically."""
    ezc3d = require()
    T, J, _ = track.positions.shape
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = np.array([1.0 / track.frame_time])
    c["parameters"]["POINT"]["LABELS"]["value"] = [_text(n) for n in track.names]
    pts = np.ones((4, J, T))
    pts[:3] = np.transpose(track.positions, (2, 1, 0)) * 1000.0  # (xyz, joint, frame), millimetres
    c["data"]["points"] = pts
    c.add_parameter("POINT", "UNITS", "mm")
    c.add_parameter("POINT", "DESCRIPTIONS", [f"{_text(n)} joint centre" for n in track.names])
    c.add_parameter("MANUFACTURER", "COMPANY", "artrack")
    c.add_parameter("MANUFACTURER", "SOFTWARE", TAG)
    c.add_parameter("ARTRACK", "FRAME", _text(track.frame)[:255])
    if track.source:
        c.add_parameter("ARTRACK", "SOURCE", _text(track.source)[:255])
    if track.rotation is not None:
        c.add_parameter("ARTRACK", "ROTATION", np.asarray(track.rotation, float).reshape(-1).tolist())
    with atomic_path(path) as tmp:
        # ezc3d appends ".c3d" to a name without it: write there, then move it to the temporary name
        target = tmp if tmp.suffix.lower() == ".c3d" else tmp.with_name(tmp.name + ".c3d")
        try:
            c.write(str(target))
            if target != tmp:
                os.replace(target, tmp)
        finally:
            if target != tmp:
                target.unlink(missing_ok=True)
