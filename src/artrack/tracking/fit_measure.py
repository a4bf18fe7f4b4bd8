"""How much of each frame's cloud a track's skin explains, without the ground truth.

:func:`fit_measure` gives :func:`artrack.tracking.run.run_tracking` its ``fit_*`` metrics and
``lost_frames`` (:func:`artrack.observation.likelihood.skin_fit`): a track that has lost the person explains
almost none of the points, however well its particles agree with each other.
"""

from __future__ import annotations

import warnings

import numpy as np

__all__ = ["fit_measure", "fit_summary"]


def fit_measure(clip, positions, clouds, head_extension: float = 0.0) -> dict:
    """The ground-truth-free fit of every tracked frame of ``clip`` (a :class:`~.run.Clip`): ``positions``
    (T, J, 3) metres the estimate's points, ``clouds`` the T clouds, ``head_extension`` (m) the skin's.

    Returns ``{"share", "distance", "lost", "metrics"}``: per frame, the share of points within
    :data:`~artrack.observation.likelihood.FIT_NEAR` of the skin, their mean distance (m) and whether the track
    is lost there (:class:`~artrack.observation.likelihood.LostTrackWarning` names the first such frame), and
    the JSON-ready summary ``metrics.json`` takes.
    """
    from ..observation.likelihood import skin_fit

    share, dist = skin_fit(clip.model, positions, clouds, clip.camera_centre, skin=getattr(clip, "skin", "half"),
                           head_extension=head_extension)
    return fit_summary(clip.name, share, dist, stacklevel=4)


def fit_summary(name: str, share, dist, *, warn: bool = True, stacklevel: int = 3) -> dict:
    """:func:`fit_measure`'s result from the per-frame ``share`` and ``distance`` (m) already measured (a live
    track measures each frame as it comes: :mod:`artrack.tracking.follow`); ``warn``: a
    :class:`~artrack.observation.likelihood.LostTrackWarning` naming ``name`` and the first lost frame."""
    from ..observation.likelihood import FIT_LOST_SHARE, FIT_NEAR, LostTrackWarning

    share, dist = np.asarray(share, dtype=np.float64), np.asarray(dist, dtype=np.float64)
    lost = share < FIT_LOST_SHARE
    frames = [int(i) + 1 for i in np.flatnonzero(lost)]
    if frames and warn:
        warnings.warn(f"{name}: the model explains almost none of the points in {len(frames)} of "
                      f"{len(lost)} tracked frames (fewer than {100 * FIT_LOST_SHARE:.0f}% within "
                      f"{100 * FIT_NEAR:.0f} cm of the skin), first frame {frames[0]}: the track is lost",
                      LostTrackWarning, stacklevel=stacklevel)
    ok = np.isfinite(share)
    metrics = {"fit_near_m": FIT_NEAR,
               "fit_share": float(np.mean(share[ok])) if ok.any() else None,
               "fit_distance_m": float(np.mean(dist[ok])) if ok.any() else None,
               "fit_share_per_frame": [None if not np.isfinite(v) else round(float(v), 4) for v in share],
               "fit_distance_per_frame_m": [None if not np.isfinite(v) else round(float(v), 5) for v in dist],
               "lost_frames": frames}
    return {"share": share, "distance": dist, "lost": lost, "metrics": metrics}
