"""How fast a person travels: from a recording's root, or from point clouds alone.

Two uses (:mod:`.regimes`): a library for a person in place is learned on the
stretches of the training recordings where the root's horizontal speed,
averaged over :data:`WINDOW` seconds, stays under :data:`WALKING_SPEED`
(:func:`in_place_segments`); and a track decides whether its subject travels
from its point clouds, never from ground truth (:func:`cloud_speed`): the
horizontal median of every frame's points, its displacement over
:data:`TRAVEL_WINDOW` seconds, and the :data:`QUANTILE` of that speed over the
input. A person who gestures, bows or kicks moves that median by centimetres
a second (0.01-0.17 m/s on the shared clips); one who walks at the slowest
pace (about 0.5 m/s) by decimetres (walks: 0.9-2.5 m/s).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ...errors import ArgumentError
from .pooled import TrainingClip

__all__ = ["WALKING_SPEED", "WINDOW", "TRAVEL_WINDOW", "MIN_SEGMENT", "QUANTILE", "root_speeds", "in_place_segments",
           "cloud_speed"]

#: horizontal speed (m/s) from which a person is taken to travel: between a standing person's sway and
#: gestures (under 0.1 m/s) and the slowest walking (about 0.5 m/s); a modelling choice, not fitted to any clip
WALKING_SPEED = 0.3
#: seconds over which a recording's root speed is averaged to find its in-place stretches: one gait cycle,
#: so that a step's sway does not count as travel
WINDOW = 1.0
#: seconds over which a track's travel is measured from its clouds: two gait cycles, so that a person who
#: steps forward and back (a kick, a punch with a lunge) nets little, while the slowest walker (0.5 m/s) nets
#: a metre. On the shared clips it separates the people in place from the walks and the run, which one second
#: does not do for the kick (the measured speeds: docs/priors-library.md)
TRAVEL_WINDOW = 2.0
#: shortest in-place stretch (frames) used for learning: the constant-velocity statistics need three frames
MIN_SEGMENT = 3
#: share of a clip's windowed speeds under the clip's speed (the 90th percentile: a person who walks for a
#: tenth of the clip is moving; a single frame of noise or a stray cluster does not make one)
QUANTILE = 0.9


def _windowed_speed(xz, frame_time: float, window: float) -> np.ndarray:
    """(T,) speed (m/s) of the horizontal track ``xz`` (T, 2): displacement across a centred window."""
    xz = np.asarray(xz, dtype=np.float64)
    T = len(xz)
    if T < 2:
        return np.zeros(T)
    h = max(1, int(round(0.5 * window / frame_time)))
    t = np.arange(T)
    a, b = np.maximum(t - h, 0), np.minimum(t + h, T - 1)
    return np.linalg.norm(xz[b] - xz[a], axis=1) / ((b - a) * frame_time)


def root_speeds(clip: TrainingClip, window: float = WINDOW) -> np.ndarray:
    """(T,) horizontal speed of the recording's pelvis (m/s), each averaged over ``window`` seconds."""
    names = clip.model.end_effector_names
    if "pelvis" not in names:
        raise ArgumentError(f"{clip.name}: the tracking skeleton has no 'pelvis' end-effector")
    p = clip.truth[:, names.index("pelvis")]
    return _windowed_speed(p[:, [0, 2]], clip.frame_time, window)


def in_place_segments(clip: TrainingClip, speed: float = WALKING_SPEED, window: float = WINDOW) -> list:
    """The stretches of ``clip`` where the root's windowed speed is under ``speed``, as clips of their own.

    Each stretch of at least :data:`MIN_SEGMENT` frames becomes a :class:`~.pooled.TrainingClip` named
    ``"NAME[a:b]"`` (frames a to b − 1 at the library's rate); differences are never taken across two.
    """
    if not (np.isfinite(speed) and speed > 0 and np.isfinite(window) and window > 0):
        raise ArgumentError(f"speed and window must be positive, got {speed!r} m/s and {window!r} s")
    still = root_speeds(clip, window) < speed
    edges = np.flatnonzero(np.diff(np.r_[0, still.astype(np.int8), 0]))
    out = []
    for a, b in zip(edges[::2], edges[1::2]):
        if b - a >= MIN_SEGMENT:
            out.append(dataclasses.replace(clip, name=f"{clip.name}[{a}:{b}]", theta=clip.theta[a:b],
                                           truth=clip.truth[a:b]))
    return out


def cloud_speed(clouds, frame_time: float, window: float = TRAVEL_WINDOW) -> float:
    """How fast the person in ``clouds`` travels (m/s), from the points alone (see the module docstring).

    ``clouds``: a sequence of (K_t, 3) point arrays, metres, y up. Frames without points are skipped (the
    median's track is interpolated across them). Fewer than two frames with points: ``nan``.
    """
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise ArgumentError(f"frame_time must be a positive number of seconds, got {frame_time!r}")
    t, xz = [], []
    for i, c in enumerate(clouds):
        c = np.asarray(c, dtype=np.float64).reshape(-1, 3)
        c = c[np.all(np.isfinite(c), axis=1)]
        if len(c):
            t.append(i)
            xz.append(np.median(c[:, [0, 2]], axis=0))
    if len(t) < 2:
        return float("nan")
    t, xz = np.array(t), np.array(xz)
    full = np.arange(t[0], t[-1] + 1)
    track = np.stack([np.interp(full, t, xz[:, 0]), np.interp(full, t, xz[:, 1])], axis=1)
    return float(np.quantile(_windowed_speed(track, frame_time, window), QUANTILE))
