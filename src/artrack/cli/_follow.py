"""``artrack track``'s sensor options (issue 31): ``--follow``, ``--idle``, ``--fps``, ``--crop``; and the live run.

``--follow`` (:func:`track_follow`) runs :func:`artrack.tracking.follow.follow_folder` on the ``--points``
folder: Ctrl-C (SIGINT) once tracks the frames already complete on disk and ends, twice ends after the
current frame; ``--idle SECONDS`` ends after that long without a new frame. Either way the run folder is
complete (written through :func:`artrack.io.rundir.save_run`, every few seconds while it runs and at the end)
and the command exits 0; a run that ends before two frames arrived writes nothing and exits 2. Progress is
one line a frame on the standard error (frames, frames a second, the frame's share of points within 3 cm of
the skin), rewritten in place on a terminal.
"""

from __future__ import annotations

import math
import signal
import sys
from pathlib import Path


from ._options import INPUT, RUN, option, parsed_by

__all__ = ["follow_option", "idle_option", "fps_option", "crop_option", "parse_crop", "track_follow",
           "sensor_options_problem"]

#: the longest --idle, seconds (a day)
MAX_IDLE = 86400.0


def follow_option():
    return option(False, "--follow", panel=INPUT,
                  help="With --points FOLDER: track the frames as they appear in the folder (.ply, .npy, .pcd, "
                       "depth PNGs), each once it is complete, until Ctrl-C or --idle; the run folder is written "
                       "as it goes and left complete.")


def idle_option():
    return option(None, "--idle", min=0.1, max=MAX_IDLE, panel=RUN, metavar="SECONDS",
                  show_default="wait until Ctrl-C",
                  help="With --follow: end after this many seconds of waiting without a new frame.")


def fps_option():
    return option(None, "--fps", min=0.1, max=1000.0, panel=INPUT,
                  show_default="the file's frame time, else 30",
                  help="With --points: frames a second of a recording whose files carry no time stamps (folders, "
                       "single files; overrides an .npz's frame_time).")


def crop_option():
    return option(None, "--crop", panel=INPUT, metavar="XMIN,XMAX,YMIN,YMAX,ZMIN,ZMAX",
                  callback=parsed_by(parse_crop),
                  show_default="no crop",
                  help="With --points: keep only the points inside this box (metres, the clouds' own frame); the "
                       "others are dropped as each frame is read.")


def parse_crop(text: str):
    """``(lo (3,), hi (3,))`` of ``"XMIN,XMAX,YMIN,YMAX,ZMIN,ZMAX"``; ``ValueError`` saying what is wrong."""
    if not isinstance(text, str):
        raise ValueError(f"takes XMIN,XMAX,YMIN,YMAX,ZMIN,ZMAX (metres), got {text!r}")
    words = [w.strip() for w in text.split(",")]
    if len(words) != 6:
        raise ValueError(f"takes 6 comma-separated numbers XMIN,XMAX,YMIN,YMAX,ZMIN,ZMAX (metres), got "
                         f"{len(words)}: {text[:80]!r}")
    try:
        v = [float(w) for w in words]
    except ValueError:
        raise ValueError(f"takes numbers XMIN,XMAX,YMIN,YMAX,ZMIN,ZMAX (metres), got {text[:80]!r}") from None
    if not all(math.isfinite(x) for x in v):
        raise ValueError(f"takes finite numbers, got {text[:80]!r}")
    for axis, (lo, hi) in zip("XYZ", (v[0:2], v[2:4], v[4:6])):
        if lo >= hi:
            raise ValueError(f"{axis}MIN {lo:g} must be below {axis}MAX {hi:g}")
    return (v[0], v[2], v[4]), (v[1], v[3], v[5])


def sensor_options_problem(points, bvh, init, follow: bool, idle, fps, crop, fit_from, learn_from_clip) -> str | None:
    """What is wrong with this combination of the sensor options, or None."""
    if points is None:
        for flag, given in (("--follow", follow), ("--idle", idle is not None), ("--fps", fps is not None),
                            ("--crop", crop is not None)):
            if given:
                extra = " (a BVH clip carries its own frame time)" if flag == "--fps" and bvh is not None else ""
                return f"{flag} is for recorded points (--points PATH){extra}"
        return None
    if idle is not None and not follow:
        return "--idle is for --follow (a folder being filled)"
    if follow:
        if not Path(points).is_dir():
            return f"--follow watches a folder of frames; {points} is not a folder"
        for flag, given in (("--init", init is not None), ("--fit-from", fit_from is not None),
                            ("--learn-from-clip", learn_from_clip)):
            if given:
                return f"{flag} is not taken with --follow: a live folder is tracked from the clouds alone"
    return None


class _Interrupts:
    """SIGINT counted instead of raised while a live run is followed: 1 finish, 2 stop now, 3 the default."""

    def __init__(self, quiet: bool):
        self.level, self.quiet, self._old = 0, quiet, None

    def __enter__(self):
        self._old = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum, frame):
        self.level += 1
        if self.level == 1 and not self.quiet:
            print("\nstopping: tracking the frames already complete (Ctrl-C again to stop now)", file=sys.stderr,
                  flush=True)
        if self.level >= 2:
            signal.signal(signal.SIGINT, self._old)  # a third Ctrl-C interrupts at once

    def __exit__(self, *exc):
        signal.signal(signal.SIGINT, self._old)
        return False

    def __call__(self) -> int:
        return self.level


def _progress(quiet: bool):
    if quiet:
        return None
    tty = sys.stderr.isatty()

    def show(frames: int, fps: float, share: float):
        fit = "no points" if not math.isfinite(share) else f"fit {100 * share:.0f}% of points within 3 cm"
        line = f"frame {frames}: {fps:.1f} frames/s, {fit}"
        sys.stderr.write(f"\r{line}\033[K" if tty else line + "\n")
        sys.stderr.flush()
    return show


def track_follow(points: Path, out: Path, config, seed: int, *, skin, up, max_points, depth_noise, frames, idle,
                 fps, crop, quiet: bool, person="largest"):
    """``artrack track --points DIR --follow``: follow, save as it goes and at the end; returns the result."""
    from ..io.pointclouds import frame_time_of
    from ..io.rundir import save_run
    from ..tracking.follow import follow_folder
    from ._config import config_extras
    from ._text import PATH_LIMIT, safe

    extras = config_extras()

    def save(result, clip):
        save_run(out, result, clip, extras=extras)

    if not quiet:
        idle_text = f", or {idle:g} s without a new frame" if idle is not None else ""
        print(f"following {safe(points, PATH_LIMIT)}: Ctrl-C to stop{idle_text}", file=sys.stderr, flush=True)
    with _Interrupts(quiet) as interrupts:
        result, _ = follow_folder(points, config=config, seed=seed, skin=skin, up=up, max_points=max_points,
                                  frame_time=frame_time_of(fps), crop=None if crop is None else parse_crop(crop),
                                  depth_noise=depth_noise, idle=idle, max_frames=frames, stop=interrupts,
                                  progress=_progress(quiet), save=save, name=Path(str(points)).name, person=person)
    if not quiet:
        f = result.metrics["follow"]
        sys.stderr.write(("\n" if sys.stderr.isatty() else "") + f"ended ({f['stopped']}): {f['frames_tracked']} "
                         f"frames tracked of {f['frames_seen']} that arrived; saved in {safe(out, PATH_LIMIT)}\n")
    return result
