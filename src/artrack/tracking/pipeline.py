"""Track a recording: ``artrack track CLIP.bvh`` as a function.

:func:`track_clip` reads a motion-capture clip (or takes one already
prepared), films it with the simulated stereo camera, and tracks it with a
:class:`~.config.TrackConfig` — by default ``artrack track``'s — so that
``artrack.track_clip(path, seed=s)`` and ``artrack track path --seed s`` give
the same estimate. Point clouds are tracked by :mod:`.points`
(:func:`~.points.track_points`, :func:`~.points.track_recorded`,
:class:`~.points.PointStream`).
"""

from __future__ import annotations

from .clip import Clip, prepare_clip
from .config import TrackConfig
from .prior_source import resolve_prior_source
from .run import TrackResult, run_tracking

__all__ = ["track_clip", "clip_for"]

#: points a frame of the simulated camera (the paper's 1000)
SIMULATED_POINTS = 1000


def clip_for(source, *, frames: int | None = None, start: int = 0, points: int = SIMULATED_POINTS,
             sensor_seed: int = 0, cameras="auto") -> Clip:
    """The clip ``artrack track`` tracks: ``source`` (a BVH path, a :class:`~artrack.core.motion.Motion`, or
    None for the built-in motion) from frame ``start``, ``frames`` frames, filmed with ``points`` points a
    frame by the simulated camera seeded ``sensor_seed`` — or by ``cameras`` of them ("auto": as many as the
    path needs within a depth camera's range; :func:`artrack.simulation.rig.place_cameras`)."""
    return prepare_clip(source, frames, points=points, sensor_seed=sensor_seed, start=start, cameras=cameras)


def track_clip(source, *, config: TrackConfig | None = None, seed=0, frames: int | None = None, start: int = 0,
               points: int = SIMULATED_POINTS, sensor_seed: int = 0, cameras="auto", fit_from=None,
               progress=None) -> TrackResult:
    """Track a recording with the simulated camera; returns the :class:`~.run.TrackResult`.

    Parameters
    ----------
    source : a BVH path, a :class:`~artrack.core.motion.Motion`, None (the built-in motion), or a
        :class:`~.clip.Clip` already prepared (then ``frames``, ``start``, ``points``, ``sensor_seed`` and
        ``cameras`` are not used)
    config : the settings; default ``TrackConfig()`` (``artrack track``'s: 3 annealed layers, the
        body-part recovery, the bundled prior source); :meth:`TrackConfig.paper` for the paper's filter
    seed : seed of the filter (int or :class:`numpy.random.SeedSequence`)
    cameras : the simulated cameras: "auto" or a count (:func:`clip_for`)
    fit_from : a recording (path or Motion) to learn the prior's variances from, instead of ``config``'s
        source
    progress : called with the number of frames tracked so far
    """
    config = TrackConfig() if config is None else config
    clip = source if isinstance(source, Clip) else clip_for(source, frames=frames, start=start, points=points,
                                                            sensor_seed=sensor_seed, cameras=cameras)
    fit = None if fit_from is None else prepare_clip(fit_from, simulate=False)
    learn_from, library, dynamics = resolve_prior_source(config, learn_from=fit)
    return run_tracking(clip, config, seed, learn_from=learn_from, library=library, dynamics=dynamics,
                        progress=progress)
