"""Motion regimes: a person who stays in place and a person who travels get different priors.

A library pooled over every recording (:func:`~.library.fit_library`) must let
each body part move as much as it does in ANY of them. Walks dominate the
spread of the root and the legs: on the shared clips, the pelvis of the pooled
library moves 16-28 mm a frame horizontally, a person raising both hands
0.2 mm. Tracking that person, the 45-dimensional spread scatters the torso and
the legs and the particles lose the arms (issue 11's leave-one-clip-out: 6-15
cm where the clip's own variances give 2-3.5 cm). A second-order model whose
root velocity was learned from walks makes it worse: wrong velocities persist.

:class:`RegimeLibrary` keeps two libraries:

* ``in_place``: learned on the stretches of the recordings where the root's
  horizontal speed, averaged over :data:`WINDOW` seconds, stays under
  :data:`WALKING_SPEED` (:func:`in_place_segments`): gestures, bows, kicks,
  and the standing start and end of walks. It is used as a random walk with
  per-limb spread (:class:`~.limbscale.PerLimbLibrary`): which limbs this
  person moves is selected by the filter;
* ``moving``: learned on all of every recording (a walker also stops and
  turns), used with the constant-velocity dynamics (:mod:`.dynamics`).

Which one a track uses is decided from the point clouds alone, never from
ground truth (:func:`cloud_speed`): the horizontal median of every frame's
points, its displacement over :data:`WINDOW` seconds, and the 90th percentile
of that speed over the clip. A person who gestures, bows or kicks moves that
median by centimetres; one who walks at the slowest pace (about 0.5 m/s) by
decimetres a second. The choice is per track (offline, over the whole input):
a recording where a person both stands and walks is tracked as moving, the
regime that does not lose the walker.

Format: JSON ``{"format": "artrack-prior-regimes", "format_version": 1,
"speed": m/s, "window": s, "in_place": library, "moving": library}`` with the
two libraries in :func:`~.library.save_library`'s format.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...core.skeleton import Skeleton
from ...errors import ArgumentError, LibraryError
from .library import DEFAULT_DYNAMICS, PriorLibrary, _clip_list, _to_json, _validate, fit_library
from .speed import MIN_SEGMENT, WALKING_SPEED, WINDOW, cloud_speed, in_place_segments

__all__ = ["RegimeLibrary", "fit_regimes", "save_regimes", "regimes_from_json", "default_regimes", "REGIMES",
           "REGIMES_FORMAT", "DEFAULT_REGIMES_PATH"]

REGIMES_FORMAT = "artrack-prior-regimes"
REGIMES_VERSION = 1
REGIMES = ("in-place", "moving")
DEFAULT_REGIMES_PATH = Path(__file__).with_name("data") / "default-regimes.json"


@dataclass(frozen=True, eq=False)
class RegimeLibrary:
    """An in-place and a moving :class:`~.library.PriorLibrary`, chosen per track from the clouds."""

    in_place: PriorLibrary
    moving: PriorLibrary
    speed: float = WALKING_SPEED
    window: float = WINDOW
    path: str | None = field(default=None, compare=False)

    def __post_init__(self):
        if not (isinstance(self.in_place, PriorLibrary) and isinstance(self.moving, PriorLibrary)):
            raise TypeError("a regime library holds two PriorLibrary objects")
        if (self.in_place.dof_names, self.in_place.end_effector_names) != \
                (self.moving.dof_names, self.moving.end_effector_names):
            raise ArgumentError("the in-place and moving libraries were learned on different skeletons")
        if not (np.isfinite(self.speed) and self.speed > 0 and np.isfinite(self.window) and self.window > 0):
            raise ArgumentError(f"speed and window must be positive, got {self.speed!r}, {self.window!r}")

    @property
    def frame_time(self) -> float:
        return self.moving.frame_time

    @property
    def n_clips(self) -> int:
        return self.moving.n_clips

    @property
    def source(self) -> str:
        """What ``metrics.json`` records as ``prior_source`` (the regime is recorded beside it)."""
        bundled = self.path is not None and Path(self.path).resolve() == DEFAULT_REGIMES_PATH.resolve()
        version = self.moving.provenance.get("artrack_version", "?")
        label = f"artrack-{version}" if bundled or self.path is None else str(self.path)
        return f"regimes:{label} ({self.n_clips} clips)"

    def check_model(self, model: Skeleton) -> None:
        self.in_place.check_model(model)
        self.moving.check_model(model)

    def uncalibrated(self) -> RegimeLibrary:
        return dataclasses.replace(self, in_place=self.in_place.uncalibrated(), moving=self.moving.uncalibrated())

    def regime_of(self, clouds, frame_time: float) -> dict:
        """``{"regime", "speed_m_s", "threshold_m_s", "window_s"}`` for a track of ``clouds``.

        A clip whose speed cannot be measured (fewer than two frames with points) is "moving": the
        regime that was the only one before regimes existed.
        """
        v = cloud_speed(clouds, frame_time, self.window)
        regime = "in-place" if np.isfinite(v) and v < self.speed else "moving"
        return {"regime": regime, "speed_m_s": None if not np.isfinite(v) else v, "threshold_m_s": self.speed,
                "window_s": self.window}

    def select(self, regime: str, dynamics: str | None = None):
        """``(library, dynamics)`` for ``regime``: the in-place library with per-limb spread and the
        random walk, or the moving library with its default dynamics; ``dynamics`` overrides either's."""
        from .limbscale import PerLimbLibrary

        if regime not in REGIMES:
            raise ArgumentError(f"regime must be one of {', '.join(REGIMES)}, got {regime!r}")
        if regime == "in-place":
            return PerLimbLibrary(self.in_place), dynamics or "random-walk"
        return self.moving, dynamics or DEFAULT_DYNAMICS

    def make_prior(self, name: str, model: Skeleton, *, regime: str = "moving", dynamics: str | None = None,
                   frame_time=None, **kw):
        """The prior ``name`` of ``regime`` (see :meth:`select`) for ``model``; keywords as
        :meth:`~.library.PriorLibrary.make_prior`."""
        lib, dyn = self.select(regime, dynamics)
        return lib.make_prior(name, model, dynamics=dyn, frame_time=frame_time, **kw)


def fit_regimes(motions, *, names=None, speed: float = WALKING_SPEED, window: float = WINDOW,
                progress=None, **kw) -> RegimeLibrary:
    """A :class:`RegimeLibrary` from recordings (:class:`~artrack.core.motion.Motion` or prepared
    :class:`~.library.TrainingClip`); keywords go to both :func:`~.library.fit_library` calls.

    Raises :class:`~artrack.errors.ArgumentError` when no recording has an in-place stretch.
    """
    clips = _clip_list(list(motions), names)
    segments = [s for c in clips for s in in_place_segments(c, speed, window)]
    if not segments:
        raise ArgumentError(f"no recording has a stretch of {MIN_SEGMENT} or more frames under {speed} m/s: "
                            f"the in-place library needs one")
    in_place = fit_library(segments, progress=progress, **kw)
    # the provenance names the recordings and the frames used, not one entry a stretch
    prov = dict(in_place.provenance, stretches=[s.name for s in segments],
                regime=f"in place: pelvis under {speed} m/s over {window} s")
    in_place = dataclasses.replace(in_place, provenance=prov)
    moving = fit_library(clips, progress=progress, **kw)
    return RegimeLibrary(in_place, moving, float(speed), float(window))


def save_regimes(lib: RegimeLibrary, path) -> None:
    """Write ``lib`` as JSON (atomically)."""
    from ...io._json import write_json

    if not isinstance(lib, RegimeLibrary):
        raise TypeError(f"lib must be a RegimeLibrary, got {type(lib).__name__}")
    write_json(path, {"format": REGIMES_FORMAT, "format_version": REGIMES_VERSION, "speed": lib.speed,
                      "window": lib.window, "in_place": _to_json(lib.in_place), "moving": _to_json(lib.moving)})


def regimes_from_json(d: dict, where: str) -> RegimeLibrary:
    """The :class:`RegimeLibrary` of a parsed file ``d`` (read from ``where``); LibraryError naming it."""
    if d.get("format_version") != REGIMES_VERSION:
        raise LibraryError(f"{where}: regimes format version {d.get('format_version')!r}, this artrack reads "
                           f"{REGIMES_VERSION} — rebuild it with `artrack learn --regimes`")
    for key in ("speed", "window"):
        v = d.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (np.isfinite(v) and v > 0):
            raise LibraryError(f"{where}: {key!r} must be a positive number, got {v!r}")
    libs = {}
    for key in ("in_place", "moving"):
        if not isinstance(d.get(key), dict):
            raise LibraryError(f"{where}: missing the {key!r} library")
        libs[key] = _validate(d[key], f"{where} ({key})")
    try:
        return RegimeLibrary(libs["in_place"], libs["moving"], float(d["speed"]), float(d["window"]), where)
    except ArgumentError as e:
        raise LibraryError(f"{where}: {e}") from None


def default_regimes() -> RegimeLibrary:
    """The regime library bundled with artrack (the shared Bandai Namco and CMU clips; see its provenance)."""
    from .mixture import load_prior_library

    if not DEFAULT_REGIMES_PATH.is_file():
        raise LibraryError(f"{DEFAULT_REGIMES_PATH}: the bundled regime library is missing from this installation")
    return load_prior_library(DEFAULT_REGIMES_PATH)
