"""CSV and JSON: a run's joint positions as plain tables, in metres and seconds.

CSV: one header line ``frame,time_s,<joint>_x,<joint>_y,<joint>_z,...`` (exactly :func:`csv_header`: artrack
recognises its own CSV by that line, :func:`artrack.io.outputs.written_by_artrack`), then one row a frame:
the frame index (from 0), its time in seconds and every joint's position in metres (9 decimals: nanometres).
No comment line (pandas and spreadsheets would take it for data), so no frame note either: the CSV is in
the frame :func:`~artrack.io.export.track.frame_of` names, which the JSON export states.

JSON: ``{"format": "artrack-export", "generator": "artrack <version>", "units": "m", "time_units": "s",
"frame": ..., "rotation": R or null, "frame_time_s", "joints": [...], "bones": [[parent, child], ...],
"run": {the run's key facts}, "frames": [{"frame": i, "t": seconds, "positions": [[x, y, z], ...]}, ...]}``;
floats as Python writes them (they read back exactly).
"""

from __future__ import annotations

import json
import math
import re

import numpy as np

from .._files import atomic_path
from ..outputs import FORMATS
from .track import TAG, Track

__all__ = ["csv_header", "write_csv", "write_json", "JSON_FORMAT"]

#: the ``"format"`` of the JSON export (artrack's JSON outputs start with it)
JSON_FORMAT = FORMATS["export"]


def _column(name) -> str:
    """A joint name as a CSV column stem: no comma, quote or control character (they would need quoting)."""
    return re.sub(r'[,"\x00-\x1f\x7f]', "_", str(name)) or "_"


def csv_header(names) -> str:
    """The CSV's first line (no newline): ``frame,time_s`` and ``<joint>_x,<joint>_y,<joint>_z`` per joint."""
    return ",".join(["frame", "time_s"] + [f"{_column(n)}_{a}" for n in names for a in "xyz"])


def write_csv(track: Track, path) -> None:
    """One row a frame (see the module docstring), written atomically."""
    T, J, _ = track.positions.shape
    flat = track.positions.reshape(T, 3 * J)
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8", newline="") as fh:
        fh.write(csv_header(track.names) + "\n")
        for i in range(T):
            fh.write(f"{i},{track.times[i]:.9f}," + ",".join(f"{v:.9f}" for v in flat[i]) + "\n")


def _finite(v):
    return None if isinstance(v, float) and not math.isfinite(v) else v


def write_json(track: Track, path) -> None:
    """The JSON export (see the module docstring), written atomically."""
    facts = {k: (_finite(v) if isinstance(v, float) else v) for k, v in track.facts.items()}
    doc = {"format": JSON_FORMAT, "generator": TAG, "units": "m", "time_units": "s", "frame": track.frame,
           "rotation": None if track.rotation is None else track.rotation.tolist(),
           "frame_time_s": track.frame_time, "joints": list(track.names), "bones": track.bones.tolist(),
           "run": facts, "source": track.source}
    head = json.dumps(doc)[:-1]  # the frames go last, one a line
    with atomic_path(path) as tmp, open(tmp, "w", encoding="utf-8") as fh:
        fh.write(head + ', "frames": [\n')
        for i in range(track.n_frames):
            row = {"frame": i, "t": float(track.times[i]), "positions": np.asarray(track.positions[i]).tolist()}
            fh.write(("" if i == 0 else ",\n") + json.dumps(row))
        fh.write("\n]}\n")
