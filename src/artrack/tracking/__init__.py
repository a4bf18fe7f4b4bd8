"""The tracking pipeline every caller uses: the command line, the Python API, the sweep and the study.

* :mod:`.config` — :class:`TrackConfig` and its presets :meth:`TrackConfig.default` (``artrack track``'s)
  and :meth:`TrackConfig.paper` (the paper's filter);
* :mod:`.clip` — a recording made ready for tracking (read, fitted, filmed);
* :mod:`.prior_source` — where the prior comes from (:func:`resolve_prior_source`, the one place);
* :mod:`.run` — one run: likelihood, prior, filter, metrics (:func:`run_tracking`);
* :mod:`.pipeline` — :func:`track_clip`, a recording;
* :mod:`.points` — :func:`track_points` (clouds alone), :func:`track_recorded` (clouds from a known start),
  :class:`PointStream` (one frame at a time);
* :mod:`.frames` — the outputs in the input's frame or the canonical one, and the transform between them.
"""

from .clip import Clip, prepare_clip, recorded_clip
from .config import TrackConfig
from .pipeline import track_clip
from .points import PointStream, track_points, track_recorded, tracker_from_points
from .prior_source import resolve_prior_source
from .run import TrackResult, run_tracking

__all__ = ["TrackConfig", "Clip", "prepare_clip", "recorded_clip", "resolve_prior_source", "TrackResult",
           "run_tracking", "track_clip", "track_points", "track_recorded", "tracker_from_points", "PointStream"]
