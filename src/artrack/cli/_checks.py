"""Checks the commands run before any work: output folders, memory, frame times, clip lengths.

Each raises an :class:`~artrack.errors.ArtrackError` that ``user_errors``
prints as one line (exit code 2). The memory model and the physical ranges
live in :mod:`artrack.tracking.resources`; the run folder's rules in
:mod:`artrack.io.rundir`.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from ..errors import ArgumentError

#: frames assumed for a clip whose length cannot be read cheaply (the memory check's guess)
GUESS_FRAMES = 1000


def check_track_memory(particles: int, points: int, frames: int, force: bool, workers: int = 1) -> None:
    """Refuse (unless ``force``) a run, or ``workers`` parallel runs, that would not fit in memory."""
    from ..tracking.resources import check_memory, run_bytes

    need = workers * run_bytes(particles, points, frames)
    what = f"{particles} particles × {points} points × {frames} frames"
    if workers > 1:
        what = f"{workers} workers each tracking {what}"
    check_memory(need, what, force)


def check_clip(clip) -> None:
    """What tracking a prepared clip needs and would only find at the end: a usable frame time and camera."""
    ft = clip.frame_time
    if isinstance(ft, bool) or not isinstance(ft, (int, float)) or not (math.isfinite(ft) and ft > 0):
        raise ArgumentError(f"{clip.source or clip.name}: frame_time must be a positive number of seconds, "
                            f"got {ft!r}")
    import numpy as np

    c = np.asarray(clip.camera_centre, dtype=float).reshape(-1)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise ArgumentError(f"{clip.source or clip.name}: the camera centre must be 3 finite numbers, got "
                            f"{c.tolist()}")


def largest_frame(clip) -> int:
    return max((len(f) for f in clip.points), default=0)


def bvh_frames(path) -> int:
    """The ``Frames:`` count a BVH file declares (read from its text, bounded), or :data:`GUESS_FRAMES`."""
    if path is None:
        from ..core.humans import default_motion
        return default_motion().n_frames
    try:
        with open(path, "rb") as fh:
            for _ in range(100000):
                line = fh.readline(4096)
                if not line:
                    break
                m = re.match(rb"\s*Frames\s*:\s*(\d{1,9})\s*$", line)
                if m:
                    return int(m.group(1))
    except OSError:
        pass
    return GUESS_FRAMES


def check_npz_out(out: Path) -> None:
    """An ``.npz`` destination: the suffix readers expect, and a writable folder."""
    if out.suffix.lower() != ".npz":
        raise ArgumentError(f"--out must end in .npz (what 'artrack track --points' reads), got {out.name!r}")
    check_writable_file(out)


def check_writable_file(out: Path) -> None:
    """A file destination whose folder can be written (tested with a real probe file)."""
    if out.is_dir():
        raise ArgumentError(f"--out {out} is a folder; give a file name")
    from ..io._files import nearest_existing, probe_writable

    try:
        probe_writable(out.parent)
    except NotADirectoryError as exc:
        raise ArgumentError(f"--out {out}: {exc}") from None
    except OSError as exc:
        raise ArgumentError(f"--out {out}: cannot write in {nearest_existing(out.parent)} "
                            f"({exc.strerror or exc})") from None


def before_tracking(out: Path, particles: int, points: int | None, frames: int | None, bvh, force: bool) -> None:
    """``artrack track``'s checks before reading anything: the output folder, and memory by the options
    (``points``: ``--sim-points``, None for recorded clouds)."""
    from ..io.rundir import check_out_dir

    check_out_dir(out)
    if points is not None:
        from ..tracking.resources import MAX_POINTS, check_count
        check_count(points, "--sim-points", MAX_POINTS)
        T = frames if frames is not None else bvh_frames(bvh)
        check_track_memory(particles, points, T, force)


def before_run(clip, particles: int, force: bool) -> None:
    """``artrack track``'s checks once the clip is prepared, before the filter starts."""
    check_clip(clip)
    check_track_memory(particles, largest_frame(clip), clip.n_frames, force)


def before_sweep(spec, out: Path, scheduler: str | None, workers: int | None, force: bool) -> None:
    """``artrack sweep``'s checks before any work: the folder is a folder, and the embedded cluster's memory.

    With ``--scheduler`` the workers' memory is the remote cluster's (not checked here)."""
    if out.exists() and not out.is_dir():
        raise ArgumentError(f"--out {out} exists and is not a folder")
    if scheduler:
        from ..experiments.sweep.guard import _host_port

        _host_port(scheduler)  # a malformed address fails here, before the folder is touched
        return
    from ..experiments.sweep.execute import _cores

    n = _cores() if workers is None else int(workers)
    if n < 1:
        raise ArgumentError(f"--workers must be a positive integer, got {workers}")
    particles = max(spec.particles)
    if spec.ground_truth == "pf":
        particles = max(particles, spec.gt_particles)
    frames = max(spec.frames if spec.frames is not None else bvh_frames(c) for c in spec.clips)
    check_track_memory(particles, spec.points, frames, force, workers=n)
