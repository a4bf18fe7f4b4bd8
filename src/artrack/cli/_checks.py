"""Checks the commands run before any work: outputs (:mod:`artrack.io.outputs`), memory, frame times, clip lengths.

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

    if clip.camera_centre is None and getattr(clip, "skin", "half") == "full":
        return  # the fused clouds of several cameras: no single camera centre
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
    import os

    from ..errors import BVHError
    from ..io._reading import check_regular_file

    try:  # a regular file only (a FIFO or a device would block or never end): BVHError naming it
        check_regular_file(path, "bvh", BVHError)
    except OSError:
        return GUESS_FRAMES  # a missing file: read_bvh says so
    try:
        with os.fdopen(os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0)), "rb") as fh:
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


def check_npz_out(out: Path, inputs=()) -> None:
    """An ``.npz`` destination: the suffix readers expect, and the output rule (:func:`check_writable_file`)."""
    if out.suffix.lower() != ".npz":
        raise ArgumentError(f"--out must end in .npz (what 'artrack track --points' reads), got {out.name!r}")
    check_writable_file(out, inputs)


def check_writable_file(out: Path, inputs=(), option: str = "--out") -> None:
    """A file destination artrack may write (:func:`artrack.io.outputs.check_output_file`): a new path in a
    writable folder or a file artrack wrote; never one of ``inputs`` (``[(label, path)]``), a special file
    or a user's file."""
    from ..io.outputs import check_output_file

    check_output_file(out, inputs, option)


def check_run_out(out: Path, inputs=()) -> None:
    """``artrack track``'s run folder: new, empty or a run folder holding only its own files, and none of
    ``inputs`` inside it (``--config`` aside: it is read whole first, and the run writes the same options back)."""
    from ..io.outputs import check_not_input
    from ..io.rundir import check_out_dir
    from ..errors import RunDirError

    check_out_dir(out)
    if Path(out).is_dir():
        for label, inp in inputs:
            if Path(inp).exists() and _inside(inp, out):
                raise RunDirError(f"--out {out} holds {label} {inp}, and a run folder is replaced whole: artrack "
                                  "never writes over its input; choose another --out")
    check_not_input(out, inputs)


def _inside(path, folder) -> bool:
    import os

    try:
        Path(os.path.realpath(path)).relative_to(os.path.realpath(folder))
    except ValueError:
        return False
    return True


def check_demo_out(out: Path, priors, inputs=()) -> None:
    """``artrack demo``'s folder: new, empty or a demo folder (one run folder a prior and ``errors.png``)."""
    from ..io._rundir_atomic import is_run_dir
    from ..io.outputs import check_folder
    from ..errors import RunDirError

    def older(d):  # a demo folder from before the marker: the priors' run folders and the figure, nothing else
        names = {p.name for p in d.iterdir() if not p.name.startswith(".")}
        return names <= set(priors) | {"errors.png"} and any(is_run_dir(d / p) for p in priors)

    check_folder(out, "demo", demo_writes(priors), legacy=older, inputs=inputs, error=RunDirError)
    for p in priors:
        check_run_out(out / p, inputs)


def demo_writes(priors) -> list[str]:
    return ["errors.png"] + [f"{p}/" for p in priors]


def before_tracking(out: Path, particles: int, points: int | None, frames: int | None, bvh, force: bool,
                    inputs=()) -> None:
    """``artrack track``'s checks before reading anything: the output folder (:func:`check_run_out`), and memory
    by the options (``points``: ``--sim-points``, None for recorded clouds)."""
    check_run_out(out, inputs)
    if points is not None:
        from ..tracking.resources import MAX_POINTS, check_count
        check_count(points, "--sim-points", MAX_POINTS)
        T = frames if frames is not None else bvh_frames(bvh)
        check_track_memory(particles, points, T, force)


def before_run(clip, particles: int, force: bool) -> None:
    """``artrack track``'s checks once the clip is prepared, before the filter starts."""
    check_clip(clip)
    check_track_memory(particles, largest_frame(clip), clip.n_frames, force)


def sweep_inputs(spec) -> list:
    """``[(label, path)]`` of a sweep's clip files (the built-in motion has none)."""
    clips = [("the clip", Path(c)) for c in spec.clips if c is not None]
    return clips + [("--train", Path(t)) for t in spec.train if t is not None]


def check_sweep_out(spec, out: Path, adopt: bool = False) -> None:
    """``artrack sweep``'s folder (:func:`artrack.experiments.sweep.folder.check_sweep_folder`), also for
    ``--dry-run``."""
    from ..experiments.sweep.folder import check_sweep_folder

    check_sweep_folder(out, spec.clip_names, sweep_inputs(spec), adopt=adopt)


def before_sweep(spec, out: Path, scheduler: str | None, workers: int | None, force: bool,
                 adopt: bool = False) -> None:
    """``artrack sweep``'s checks before any work: the folder (:func:`check_sweep_out`), and the embedded
    cluster's memory.

    With ``--scheduler`` the workers' memory is the remote cluster's (not checked here)."""
    check_sweep_out(spec, out, adopt)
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
