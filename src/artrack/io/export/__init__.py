"""Export a run folder's joint positions to the formats other tools read (``artrack export``).

:func:`export_run` reads a run folder (:func:`artrack.io.rundir.load_run`), takes its joint positions per
frame with their names and times (:mod:`.track`) and writes one file in one of :data:`FORMATS`:

=======  ===================================================================  =====  ==================
format   what                                                                 units  needs
=======  ===================================================================  =====  ==================
csv      one row a frame: ``frame,time_s,<joint>_x,_y,_z`` (:mod:`.tables`)     m      —
json     ``{"format": "artrack-export", "joints", "frames": [{"t", "positions"}]}``  m  —
trc      OpenSim's marker file (:mod:`.trc`)                                  mm     —
c3d      the biomechanics point file (:mod:`.c3d`)                            mm     ezc3d (``export``)
bvh      the run's ``estimate.bvh`` (the angles on the tracking skeleton)     m      —
rrd      a Rerun recording: joints, bones, clouds, curve (:mod:`.rrd`)         m      rerun-sdk (``rerun``)
=======  ===================================================================  =====  ==================

Positions are ``estimate.npz``'s ``positions`` as they are, in the frame the run's estimate is in
(:func:`.track.frame_of`; JSON, C3D and RRD say which in their metadata). The output goes through
:func:`artrack.io.outputs.check_output_file` before anything is read (never over a user's file or over a
file of the run folder) and is written atomically. A missing optional library is an
:class:`~artrack.errors.ArgumentError` naming the extra to install, raised before any work.
"""

from __future__ import annotations

from pathlib import Path

from ...errors import ArgumentError

__all__ = ["FORMATS", "SUFFIXES", "export_run", "format_of"]

#: the formats, in the order the help lists them
FORMATS = ("csv", "json", "c3d", "trc", "bvh", "rrd")
#: the suffix that implies each format
SUFFIXES = {f".{f}": f for f in FORMATS}


def format_of(path, format: str | None = None) -> str:  # noqa: A002
    """``format`` checked, or the format ``path``'s suffix implies; :class:`ArgumentError` otherwise."""
    if format is not None:
        f = str(format).lower()
        if f not in FORMATS:
            raise ArgumentError(f"format must be one of {', '.join(FORMATS)}, got {format!r}")
        return f
    suffix = Path(path).suffix.lower()
    if suffix not in SUFFIXES:
        raise ArgumentError(f"cannot tell the format from {Path(path).name!r}: give a file ending in "
                            f"{', '.join(SUFFIXES)} or a format ({', '.join(FORMATS)})")
    return SUFFIXES[suffix]


def _require(fmt: str) -> None:
    if fmt == "c3d":
        from .c3d import require
        require()
    elif fmt == "rrd":
        from .rrd import require
        require()


def export_run(run_dir, path, format: str | None = None, *, option: str = "--out") -> Path:  # noqa: A002
    """Write the run folder ``run_dir``'s joint positions to ``path`` in ``format`` (default: from the suffix).

    Returns ``path``. Raises :class:`ArgumentError` for an unknown format, a missing optional library or an
    output artrack may not write (:func:`artrack.io.outputs.check_output_file`; ``option`` names it in the
    message), and :class:`~artrack.errors.RunDirError` for a missing or corrupt run folder — all before
    anything is written.
    """
    from ..outputs import check_output_file
    from ..rundir import load_run
    from .track import track_of

    fmt = format_of(path, format)
    out = check_output_file(path, [("the run folder", Path(run_dir))], option)
    _require(fmt)
    if fmt == "bvh":
        _export_bvh(Path(run_dir), out)
        return out
    track = track_of(load_run(run_dir), source=str(run_dir))
    if fmt == "csv":
        from .tables import write_csv as write
    elif fmt == "json":
        from .tables import write_json as write
    elif fmt == "trc":
        from .trc import write_trc as write
    elif fmt == "c3d":
        from .c3d import write_c3d as write
    else:
        from .rrd import write_rrd as write
    write(track, out)
    return out


def _export_bvh(run_dir: Path, out: Path) -> None:
    """The run's ``estimate.bvh`` read (metres, as the run wrote it) and written again by the same writer."""
    from ...errors import RunDirError
    from ..bvh import read_bvh, write_bvh
    from ..rundir import load_run

    load_run(run_dir)  # the same checks as every format: a run folder, whole
    src = run_dir / "estimate.bvh"
    if not src.is_file():
        raise RunDirError(f"{src} not found: the run folder holds no estimate.bvh (written by 'artrack track')")
    write_bvh(out, read_bvh(src, scale="m"))
