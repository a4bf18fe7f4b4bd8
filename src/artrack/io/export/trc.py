"""TRC: the marker file of Motion Analysis, as OpenSim's ``TRCFileAdapter`` reads and writes it.

The layout (tab-separated; lines 1–5 the header, then a blank line, then one row a frame)::

    PathFileType  4  (X/Y/Z)  <file name>  artrack <version>
    DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  OrigNumFrames
    30  30  T  J  mm  30  1  T
    Frame#  Time  <joint 1>  ""  ""  <joint 2>  ...
    ""  ""  X1  Y1  Z1  X2  Y2  Z2 ...

    1  0.000000  x  y  z  ...

OpenSim reads the first line whole, checking only that it starts with ``PathFileType``; its fifth field
names artrack as the file's source (the mark :func:`artrack.io.outputs.written_by_artrack` recognises,
with the key line after it). Frames are numbered from 1 (frame 0 of the run is ``Frame# 1`` at time 0), as
OpenSim writes them. Positions in millimetres (``Units mm``, the convention of marker files), 6 decimals.
TRC has no room for a frame note: the positions are in the frame
:func:`~artrack.io.export.track.frame_of` names (the JSON and C3D exports state it).

:func:`read_trc` reads this layout back (and OpenSim's own files), converting to metres by ``Units``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .._files import atomic_path
from .._reading import BVH_MAX_BYTES, read_input_text
from ...errors import ArgumentError
from .track import TAG, Track

__all__ = ["write_trc", "read_trc", "TRC_KEYS", "UNIT_METRES"]

#: the second header line, in this order
TRC_KEYS = ("DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units", "OrigDataRate", "OrigDataStartFrame",
            "OrigNumFrames")
#: metres per unit of a TRC's ``Units``
UNIT_METRES = {"mm": 1e-3, "cm": 1e-2, "dm": 1e-1, "m": 1.0}


def _field(text: str) -> str:
    """``text`` as one header field: no tab, newline or other control character, never empty."""
    return re.sub(r"[\x00-\x1f\x7f]+", "_", str(text)) or "_"


def write_trc(track: Track, path, units: str = "mm") -> None:
    """The TRC of ``track`` (see the module docstring) at ``path``, written atomically."""
    if units not in UNIT_METRES:
        raise ArgumentError(f"TRC units must be one of {sorted(UNIT_METRES)}, got {units!r}")
    T, J, _ = track.positions.shape
    rate = f"{1.0 / track.frame_time:.10g}"
    scale = 1.0 / UNIT_METRES[units]
    lines = ["\t".join(["PathFileType", "4", "(X/Y/Z)", _field(Path(path).name), TAG]),
             "\t".join(TRC_KEYS),
             "\t".join([rate, rate, str(T), str(J), units, rate, "1", str(T)]),
             "\t".join(["Frame#", "Time"] + [f"{_field(n)}\t\t" for n in track.names]).rstrip("\t"),
             "\t\t" + "\t".join(f"{a}{j + 1}" for j in range(J) for a in "XYZ"),
             ""]
    flat = track.positions.reshape(T, 3 * J) * scale
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write("\n".join(lines) + "\n")
        for i in range(T):
            fh.write(f"{i + 1}\t{track.times[i]:.9f}\t" + "\t".join(f"{v:.6f}" for v in flat[i]) + "\n")


def _bad(path, msg):
    raise ArgumentError(f"{path}: not a TRC marker file: {msg}")


def read_trc(path) -> dict:
    """A TRC file read back: ``{"header": line 1, "meta": {key: text}, "markers": (J,), "frame": (T,) int,
    "time": (T,) s, "positions": (T, J, 3) metres}`` (missing coordinates NaN)."""
    text = read_input_text(path, "TRC marker file", BVH_MAX_BYTES, ArgumentError)
    lines = text.splitlines()
    if len(lines) < 5 or not lines[0].split() or lines[0].split()[0] != "PathFileType":
        _bad(path, "the first line must start with PathFileType")
    keys = [k for k in re.split(r"[\t\r]", lines[1]) if k]
    values = [v for v in re.split(r"[\t\r]", lines[2]) if v]
    if tuple(keys) != TRC_KEYS or len(values) != len(keys):
        _bad(path, f"line 2 must be the keys {' '.join(TRC_KEYS)} and line 3 a value each")
    meta = dict(zip(keys, values))
    units = meta["Units"].lower()
    if units not in UNIT_METRES:
        _bad(path, f"Units {meta['Units']!r} is none of {sorted(UNIT_METRES)}")
    labels = [c for c in re.split(r"[\t\r]", lines[3]) if c]
    if labels[:2] != ["Frame#", "Time"]:
        _bad(path, "line 4 must start with Frame# and Time")
    markers = labels[2:]
    J = len(markers)
    if J != int(meta["NumMarkers"]):
        _bad(path, f"NumMarkers is {meta['NumMarkers']} but line 4 names {J} markers")
    xyz = [c for c in re.split(r"[\t\r]", lines[4]) if c]
    if xyz != [f"{a}{j + 1}" for j in range(J) for a in "XYZ"]:
        _bad(path, "line 5 must be X1 Y1 Z1 X2 ...")
    rows = []
    for n, line in enumerate(lines[5:], start=6):
        cells = line.rstrip("\r").split("\t")
        if not rows and not line.strip():
            continue  # the blank line(s) between the header and the data
        if not line.strip():
            break  # as OpenSim: an empty line ends the data
        if len(cells) < 2 + 3 * J:
            cells += [""] * (2 + 3 * J - len(cells))
        try:
            rows.append([float(c) if c.strip() else np.nan for c in cells[:2 + 3 * J]])
        except ValueError:
            _bad(path, f"line {n}: not numbers")
    data = np.array(rows, dtype=float).reshape(len(rows), 2 + 3 * J)
    return {"header": lines[0], "meta": meta, "markers": tuple(markers), "frame": data[:, 0].astype(int),
            "time": data[:, 1], "positions": data[:, 2:].reshape(-1, J, 3) * UNIT_METRES[units]}
