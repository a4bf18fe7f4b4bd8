"""What every export writes: a run's joint positions per frame, with their names, times, units and frame.

:func:`track_of` turns a run folder read back (:class:`artrack.io.rundir.RunOutput`) into a :class:`Track`:
the positions exactly as ``estimate.npz`` holds them (metres, in the frame the run's estimate is in), the
time of every frame (``frame index × frame_time``, seconds, frame 0 at 0), the skeleton's bones (for the
line strips of a viewer), the clouds, one curve per frame (the error against the recording, else the fit
measure) and the run's key facts. The writers (one module a format) take a :class:`Track` and a path; they
know nothing of run folders.

The frame. The estimate is in the run's own frame (README, "The outputs"): the input's for a BVH clip and
for clouds tracked from a given start, and — in runs whose metrics hold ``initialisation.rotation`` — the
tracker's canonical Y-up frame, where ``p_canonical = R p_input``; a run whose metrics name the frame
(``metrics["frame"]``: ``"input"`` or ``"canonical"``, as ``artrack track --frame`` writes it) is taken at
its word, R then being the transform stored beside it. :func:`frame_of` says which in one line,
and the writers put that line (and R where there is one) in the file's header or metadata where the format
has room, so a reader can turn the positions back into the input's frame (``positions @ R``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..._version import __version__

__all__ = ["Track", "track_of", "frame_of", "FACTS", "TAG"]

#: what artrack writes into an export that has room for it
TAG = f"artrack {__version__}"
#: the run's metrics every export that has room for metadata carries (those present)
FACTS = ("clip", "prior", "particles", "seed", "frames", "tracked_frames", "frame_time", "skin", "error_m",
         "max_frame_error_m", "smoothness_m", "truth_smoothness_m", "fit_share", "fit_distance_m", "lost_frames",
         "mean_ess")


@dataclass(frozen=True)
class Track:
    """A run's joints over time, in metres and seconds (what the writers write).

    ``names`` (J,) the joints; ``positions`` (T, J, 3) metres; ``times`` (T,) seconds; ``frame_time``
    seconds; ``bones`` (B, 2) joint-index pairs (parent, child); ``frame`` one line naming the coordinate
    frame; ``rotation`` the 3×3 R of ``p_canonical = R p_input`` when the positions are in the canonical
    frame, else None; ``points`` the clouds (T arrays (K_t, 3), metres, same frame); ``curve`` ``(name,
    unit, values (T,))`` with NaN at frames without a value (frame 0, which is given, not tracked), or None;
    ``facts`` the run's :data:`FACTS`; ``source`` the run folder.
    """

    names: tuple
    positions: np.ndarray
    times: np.ndarray
    frame_time: float
    bones: np.ndarray
    frame: str
    rotation: np.ndarray | None = None
    points: list = field(default_factory=list)
    curve: tuple | None = None
    facts: dict = field(default_factory=dict)
    source: str = ""

    @property
    def n_frames(self) -> int:
        return int(self.positions.shape[0])


def frame_of(metrics: dict) -> tuple[str, np.ndarray | None]:
    """``(one line naming the frame, R or None)`` of a run's estimate, from its ``metrics.json``."""
    named = metrics.get("frame")
    init = metrics.get("initialisation")
    R = init.get("rotation") if isinstance(init, dict) else None
    try:
        R = None if R is None else np.asarray(R, dtype=float).reshape(3, 3)
    except (TypeError, ValueError):
        R = None
    if R is not None and not np.all(np.isfinite(R)):
        R = None
    if isinstance(named, str) and named:
        named = "".join(c for c in named[:64] if c.isprintable())
        text = f"the run's {named} frame"
        if named == "canonical" and R is not None:
            text = "the tracker's canonical frame (+Y up); p_canonical = R p_input, so positions @ R is the input's"
        elif R is not None:
            text += "; the canonical frame (+Y up) is p_canonical = R p_input"
        return text, R
    if R is not None:  # --points without --init, in runs that keep the estimate in the canonical frame
        return ("the tracker's canonical frame (+Y up); p_canonical = R p_input, so positions @ R is the "
                "input's"), R
    return "the input's frame (a BVH clip's recording turned +Y up; clouds tracked from a given start: theirs)", None


def _curve(run, T: int) -> tuple | None:
    """The error per frame against the recording, else the fit measure per frame: (name, unit, (T,) values)."""
    def padded(values):
        v = np.asarray(values, dtype=float).reshape(-1)
        if len(v) != T - 1:
            return None
        return np.concatenate([[np.nan], v])

    if run.error_per_frame is not None:
        v = padded(run.error_per_frame)
        if v is not None:
            return "error", "m", v
    share = run.metrics.get("fit_share_per_frame")
    if isinstance(share, list):
        try:
            v = padded([np.nan if s is None else s for s in share])
        except (TypeError, ValueError):
            v = None
        if v is not None:
            return "fit_share", "1", v
    return None


def track_of(run, source="") -> Track:
    """The :class:`Track` of a run folder read back by :func:`artrack.io.rundir.load_run`."""
    positions = np.asarray(run.positions, dtype=float)
    T = positions.shape[0]
    ft = float(run.frame_time)
    frame, R = frame_of(run.metrics)
    facts = {k: run.metrics[k] for k in FACTS if k in run.metrics}
    facts["frame_time"] = ft
    return Track(names=tuple(run.joint_names), positions=positions, times=np.arange(T) * ft, frame_time=ft,
                 bones=np.asarray(run.bones, dtype=int).reshape(-1, 2), frame=frame, rotation=R,
                 points=list(run.points), curve=_curve(run, T), facts=facts, source=str(source))
