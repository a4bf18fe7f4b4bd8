"""RRD: a Rerun recording of a run, through rerun-sdk (the optional extra ``artrack[rerun]``).

What it holds, on two timelines — ``frame`` (the run's frame index, from 0) and ``time`` (seconds, frame 0
at 0):

* ``world/skeleton/joints``: the joints as ``Points3D`` labelled with their names (metres, the run's frame);
* ``world/skeleton/bones``: the skeleton as ``LineStrips3D``, one two-point strip a bone (parent, child);
* ``world/points``: the clouds tracked, where the run holds them;
* ``curves/error`` (m, against the recording) or else ``curves/fit_share`` (the fit measure) as
  ``Scalars``, from frame 1 (frame 0 is given, not tracked).

The recording's application id is ``artrack`` (what :func:`artrack.io.outputs.written_by_artrack`
recognises in the file's header) and its name ``artrack <version>: <run folder>``; the recording property
``artrack`` holds the units, the coordinate frame, the rotation to the canonical frame (where the run has
one) and the run's key facts. Read it back with ``rerun.chunk.RrdReader`` or open it in the Rerun viewer
(``rerun FILE.rrd``). rerun is imported only here: :func:`require` says which extra to install.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

from .._files import atomic_path
from ...errors import ArgumentError
from .track import TAG, Track

__all__ = ["require", "write_rrd", "EXTRA", "APPLICATION_ID"]

#: the install that brings rerun-sdk
EXTRA = "pip install 'artrack[rerun]' (or: pip install rerun-sdk)"
APPLICATION_ID = "artrack"


def require():
    """The ``rerun`` module, or an :class:`ArgumentError` saying how to install it."""
    try:
        import rerun
    except ImportError:
        raise ArgumentError(f"--format rrd needs the rerun-sdk package (0.23 or later), which is not installed: "
                            f"{EXTRA}") from None
    return rerun


def _facts(track: Track) -> str:
    facts = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in track.facts.items()}
    return json.dumps({"units": "m", "time_units": "s", "frame": track.frame,
                       "rotation": None if track.rotation is None else track.rotation.tolist(), "run": facts})


def write_rrd(track: Track, path) -> None:
    """The Rerun recording of ``track`` (see the module docstring) at ``path``, written atomically."""
    rr = require()
    rec = rr.RecordingStream(APPLICATION_ID, send_properties=True)
    if not rec.is_enabled():
        raise ArgumentError(f"{path}: rerun's logging is switched off (RERUN={os.environ.get('RERUN', 'off')} in "
                            "the environment); unset RERUN to write a recording")
    with atomic_path(path) as tmp:
        try:
            rec.save(tmp)
            rec.send_recording_name(f"{TAG}: {track.source}" if track.source else TAG)
            rec.send_property("artrack", rr.AnyValues(generator=TAG, description=_facts(track)))
            bones = track.bones
            curve = track.curve
            for i in range(track.n_frames):
                rec.set_time("frame", sequence=i)
                rec.set_time("time", duration=float(track.times[i]))
                p = track.positions[i]
                rec.log("world/skeleton/joints", rr.Points3D(p, labels=list(track.names)))
                if len(bones):
                    rec.log("world/skeleton/bones", rr.LineStrips3D(np.stack([p[bones[:, 0]], p[bones[:, 1]]], 1)))
                if i < len(track.points) and len(track.points[i]):
                    rec.log("world/points", rr.Points3D(np.asarray(track.points[i], float)))
                if curve is not None and np.isfinite(curve[2][i]):
                    rec.log(f"curves/{curve[0]}", rr.Scalars(float(curve[2][i])))
            rec.flush()
        finally:
            rec.disconnect()
        if os.path.getsize(tmp) == 0:
            raise ArgumentError(f"{path}: rerun wrote nothing (is its logging switched off?)")
