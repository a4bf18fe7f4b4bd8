"""Two motion regimes, moving and standing: a person who travels and a person who stays in place.

A library pooled over every recording (:func:`~.pooled.fit_library`) must let
each body part move as much as it does in ANY of them, and walks dominate the
spread of the root and the legs: the pooled pelvis moves far more a frame than
that of a person gesturing in place. Tracking a person in place with it
scatters the torso and legs and loses the arms, well behind the clip's own
variances. A walker, in turn, needs a velocity on the legs as well as the root
(``fit_library(velocity="legs")``), which makes a person standing worse. The
measurements are in docs/priors-library.md ("Two regimes, standing and moving,
and the first velocity").

:class:`RegimeLibrary` holds one library of each (one file, format
:data:`REGIMES_FORMAT`, ``artrack learn --regimes``; :func:`fit_regimes`):

* ``moving``: every frame of every recording, with the velocity on the root and
  the legs, used with the constant-velocity dynamics;
* ``standing``: the stretches of the recordings where the pelvis moves slower
  than :data:`~.speed.WALKING_SPEED` over :data:`~.speed.WINDOW`
  (:func:`~.speed.in_place_segments`: gestures, bows, kicks, a walker's
  standing start), with the root's velocity. A track in this regime uses it as
  a random walk with per-limb spread (:class:`~.limbscale.PerLimbLibrary`:
  which limbs this person moves is selected by the filter). Leave-one-clip-out
  on the shared clips of a person in place it tracks better than the pooled
  library with the root's velocity, for every prior, though not as well as the
  clips' own variances (docs/priors-library.md).

Its :attr:`~RegimeLibrary.choice` says how a tracker picks the regime
(:meth:`RegimeLibrary.choose`; :func:`artrack.tracking.run.run_tracking`
records ``metrics["regime"]``):

* ``"clouds"`` (the default): once, from the whole input's point clouds, never
  its ground truth (:func:`~.speed.cloud_speed`: the 90th percentile of the
  clouds' horizontal median's speed over two seconds): "moving" from
  :data:`~.speed.WALKING_SPEED` up, and when it cannot be measured. A person
  who stands, then walks, is tracked as moving.
* ``"start"``: once, before the first step, from the root's horizontal speed at
  the start — the posterior mean of the two-point differencing of
  :mod:`.start` (the first two clouds' displacement weighed against the
  library's velocity spread, so that noisy or sparse clouds count for
  little); "standing" also when the clouds are too sparse to tell
  (:meth:`RegimeLibrary.at_start`). What a tracker that sees one frame at a
  time can do (:func:`artrack.tracking.points.tracker_from_points`).
* ``"mixture"``: a :class:`~.mixture.MixturePrior` of both, which the filter
  selects between particle by particle (labels resampled with their particles,
  switching with :data:`~.mixture.SWITCHING` a frame), an interacting multiple
  model. "moving" is the legs library's prior; "standing" is the standing
  library's constant-velocity prior with the same velocity columns, so that a
  particle keeps its root velocity across a switch — on the root DoFs the
  standing library's damping, spread and noise, on the legs' DoFs damping 0,
  spread 0 and noise 0 (the legs' velocity is dropped on the first standing
  step). :meth:`RegimeLibrary.make_prior` gives it. It was measured worse than
  the choice at the start on most of the shared clips, so it is an option
  (docs/tried-and-not-kept.md). A likely reason, not tested: half the
  particles move by the wrong regime, and with a small effective sample size
  the selection is greedy: the regime that fits one frame best wins rather
  than the one that fits the motion.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...core.skeleton import Skeleton
from ...errors import ArgumentError, LibraryError
from ..state.dynamics import ConstantVelocityPrior
from .pooled import DEFAULT_DYNAMICS, PriorLibrary, _clip_list, _to_json, _validate, read_library_json
from ..state.mixture import SWITCHING, MixturePrior
from .speed import TRAVEL_WINDOW, WALKING_SPEED, WINDOW, cloud_speed, in_place_segments

__all__ = ["RegimeLibrary", "standing_component", "start_speed", "fit_regimes", "CHOICES", "WALKING_SPEED",
           "save_regimes", "regimes_from_json", "default_regimes", "REGIMES", "REGIMES_FORMAT", "DEFAULT_REGIMES_PATH"]

#: the components' names, in the mixture's order
REGIMES = ("moving", "standing")
REGIMES_FORMAT = "artrack-prior-regimes"
REGIMES_VERSION = 1
#: how a tracker picks the regime: "clouds" (once, from the whole input's clouds), "start" (once, from the
#: root's speed over the first two clouds) or "mixture" (per particle and frame, the filter's choice)
CHOICES = ("clouds", "start", "mixture")
#: the bundled two-regime library, learned from every shared clip (``make library``; see its provenance)
DEFAULT_REGIMES_PATH = Path(__file__).with_name("data") / "default-regimes.json"


def standing_component(standing: ConstantVelocityPrior, dofs) -> ConstantVelocityPrior:
    """``standing`` (velocity on its own DoFs) with velocity columns for ``dofs`` (a superset, the moving
    component's): its own damping, spread and noise where it has them, 0 on the others."""
    dofs = np.asarray(dofs, dtype=np.int64)
    own = {int(d): j for j, d in enumerate(standing.dofs)}
    if not set(own) <= set(dofs.tolist()):
        raise ArgumentError("the standing regime's velocity DoFs must be among the moving regime's")
    pick = np.array([own.get(int(d), -1) for d in dofs])
    has = pick >= 0

    def take(v):
        return np.where(has, np.asarray(v)[np.maximum(pick, 0)], 0.0)

    return ConstantVelocityPrior(standing.base, dofs, take(standing.damping), take(standing.spread),
                                 take(standing.noise))


@dataclass(frozen=True)
class RegimeLibrary:
    """A moving (legs' velocity) and a standing (root velocity) library of one skeleton; see the module
    docstring. ``make_prior`` gives a two-component :class:`~.mixture.MixturePrior` (constant velocity)
    or, for the random walk, the standing library's prior alone (neither has a velocity then)."""

    moving: PriorLibrary
    standing: PriorLibrary
    switching: float = SWITCHING
    path: str | None = field(default=None, compare=False)
    choice: str = "clouds"

    def __post_init__(self):
        if self.choice not in CHOICES:
            raise ArgumentError(f"the regime choice must be one of {', '.join(CHOICES)}, got {self.choice!r}")
        for name in ("moving", "standing"):
            if not isinstance(getattr(self, name), PriorLibrary):
                raise TypeError(f"{name} must be a PriorLibrary, got {type(getattr(self, name)).__name__}")
        if self.moving.dof_names != self.standing.dof_names or \
                self.moving.end_effector_names != self.standing.end_effector_names:
            raise ArgumentError("the moving and standing libraries were learned on different skeletons")
        if not np.isclose(self.moving.frame_time, self.standing.frame_time):
            raise ArgumentError("the moving and standing libraries have different frame times")

    @property
    def frame_time(self) -> float:
        return self.standing.frame_time

    @property
    def n_clips(self) -> int:
        return self.moving.n_clips  # the standing library's "clips" are the recordings' in-place stretches

    @property
    def source(self) -> str:
        """What ``metrics.json`` records as ``prior_source``."""
        bundled = self.path is not None and Path(self.path).resolve() == DEFAULT_REGIMES_PATH.resolve()
        version = self.standing.provenance.get("artrack_version", "?")
        label = f"artrack-{version}" if bundled or self.path is None else str(self.path)
        return f"regimes:{label} (moving and standing, {self.n_clips} clips)"

    @property
    def trunk_prior(self):
        """The two regimes' :class:`~.trunk.TrunkPrior` s pooled by their frames (a track that has not chosen
        its regime), or None."""
        from ..trunk import pool_trunks

        return pool_trunks([self.moving.trunk_prior, self.standing.trunk_prior])

    def uncalibrated(self) -> RegimeLibrary:
        return dataclasses.replace(self, moving=self.moving.uncalibrated(), standing=self.standing.uncalibrated())

    def check_model(self, model: Skeleton) -> None:
        self.moving.check_model(model)
        self.standing.check_model(model)

    def regime(self, name: str) -> PriorLibrary:
        """The library of the regime ``name`` ("moving" or "standing")."""
        if name not in REGIMES:
            raise ArgumentError(f"regime must be one of {', '.join(REGIMES)}, got {name!r}")
        return self.moving if name == "moving" else self.standing

    def at_start(self, model: Skeleton, points0, points1, frame_time: float) -> tuple[str, float | None]:
        """``(regime, speed)``: "moving" when the root's posterior mean speed at the start (m/s, from the first
        two clouds, :func:`start_speed`) is at least :data:`WALKING_SPEED`, else "standing" (also when the
        clouds are too sparse to tell: speed None)."""
        cv = self.moving.make_prior("angular", model, dynamics="constant-velocity", frame_time=frame_time)
        speed = start_speed(cv, points0, points1, frame_time)
        return ("moving" if speed is not None and speed >= WALKING_SPEED else "standing"), speed

    def from_clouds(self, clouds, frame_time: float) -> dict:
        """``{"regime", "speed_m_s", "threshold_m_s", "window_s"}`` for a track of ``clouds`` (the whole
        input; :func:`~.speed.cloud_speed`); "moving" when the speed cannot be measured (fewer than two
        frames with points), the regime that does not lose a walker."""
        v = cloud_speed(clouds, frame_time, TRAVEL_WINDOW)
        regime = "standing" if np.isfinite(v) and v < WALKING_SPEED else "moving"
        return {"regime": regime, "speed_m_s": None if not np.isfinite(v) else v, "threshold_m_s": WALKING_SPEED,
                "window_s": TRAVEL_WINDOW}

    def choose(self, model: Skeleton, clouds, frame_time: float) -> dict | None:
        """The regime of a track of ``clouds`` by :attr:`choice` (a dict with ``"regime"``, ``"speed_m_s"``
        and ``"choice"``), or None for the mixture (every particle carries its own)."""
        if self.choice == "mixture":
            return None
        if self.choice == "clouds":
            out = self.from_clouds(clouds, frame_time)
        else:
            if len(clouds) < 2:
                raise ArgumentError("choosing the regime at the start needs two clouds")
            name, speed = self.at_start(model, clouds[0], clouds[1], frame_time)
            out = {"regime": name, "speed_m_s": speed, "threshold_m_s": WALKING_SPEED}
        return {**out, "choice": self.choice}

    def select(self, regime: str, dynamics: str | None = None):
        """``(library, dynamics)`` of a track in ``regime``: the standing library with per-limb spread and
        the random walk, or the moving library with constant velocity; ``dynamics`` overrides either's."""
        from .per_limb import PerLimbLibrary

        lib = self.regime(regime)
        if regime == "standing":
            return PerLimbLibrary(lib), dynamics or "random-walk"
        return lib, dynamics or DEFAULT_DYNAMICS

    def make_prior(self, name: str, model: Skeleton, *, dynamics: str = "random-walk", **kw):
        """The two-regime prior ``name`` for ``model`` (keywords as :meth:`PriorLibrary.make_prior`): the
        mixture of both regimes, whatever :attr:`choice` (a tracker that chooses at the start asks
        :meth:`at_start` and :meth:`regime` first; see :func:`artrack.tracking.run.run_tracking`)."""
        if dynamics == "random-walk":
            return self.standing.make_prior(name, model, dynamics=dynamics, **kw)
        moving = self.moving.make_prior(name, model, dynamics=dynamics, **kw)
        standing = self.standing.make_prior(name, model, dynamics=dynamics, **kw)
        if not (isinstance(moving, ConstantVelocityPrior) and isinstance(standing, ConstantVelocityPrior)):
            raise ArgumentError("the two-regime prior needs constant-velocity priors from both libraries")
        frame_time = kw.get("frame_time")
        r = 1.0 if frame_time is None else float(frame_time) / self.frame_time
        return MixturePrior([moving, standing_component(standing, moving.dofs)],
                            switching=min(1.0, self.switching * r), names=list(REGIMES))


def start_speed(cv: ConstantVelocityPrior, points0, points1, frame_time: float) -> float | None:
    """The root's horizontal speed (m/s) at the start: the posterior mean of :mod:`.start` (the clouds'
    displacement weighed against ``cv``'s velocity spread), or None when a cloud is too sparse."""
    from ..state.start import _update, cloud_step, root_translations

    step = cloud_step(points0, points1)
    if step is None:
        return None
    v = _update(cv, np.zeros((1, cv.state_dim)), step[0], step[1], np.array([0.0, 1.0, 0.0]))[0]
    moved = sum((v[j] * a for j, a in root_translations(cv)), np.zeros(3))
    return float(np.hypot(moved[0], moved[2]) / float(frame_time))


def fit_regimes(clips, *, names=None, switching: float = SWITCHING, choice: str = "clouds", progress=None,
                **kw) -> RegimeLibrary:
    """Both regimes from recordings (:class:`~artrack.core.motion.Motion` or prepared
    :class:`~.pooled.TrainingClip`): :func:`~.pooled.fit_library` with ``velocity="legs"`` on all of
    them (moving) and with ``velocity="root"`` on their in-place stretches (standing); keywords go to both.

    Recordings without any in-place stretch (a set of walks) give a standing library of all their frames,
    and its provenance says so.
    """
    from .pooled import fit_library

    if "velocity" in kw:
        raise ArgumentError("fit_regimes chooses each regime's velocity scope itself (legs, root)")
    clips = _clip_list(list(clips), names)
    segments = [seg for c in clips for seg in in_place_segments(c)]
    standing = fit_library(segments or clips, velocity="root", progress=progress, **kw)
    where = (f"the stretches where the pelvis moves under {WALKING_SPEED} m/s over {WINDOW} s" if segments else
             f"all frames: no recording has a stretch under {WALKING_SPEED} m/s")
    standing = dataclasses.replace(standing, provenance=dict(
        standing.provenance, regime=f"standing: {where}", recordings=[c.name for c in clips],
        stretches=[seg.name for seg in segments]))
    moving = fit_library(clips, velocity="legs", progress=progress, **kw)
    return RegimeLibrary(moving, standing, switching, choice=choice)


def save_regimes(lib: RegimeLibrary, path) -> None:
    """Write ``lib`` as JSON (atomically), format :data:`REGIMES_FORMAT`."""
    from ...io._json import write_json

    if not isinstance(lib, RegimeLibrary):
        raise TypeError(f"lib must be a RegimeLibrary, got {type(lib).__name__}")
    write_json(path, {"format": REGIMES_FORMAT, "format_version": REGIMES_VERSION, "switching": lib.switching,
                      "choice": lib.choice, "moving": _to_json(lib.moving), "standing": _to_json(lib.standing)})


def regimes_from_json(d: dict, where: str) -> RegimeLibrary:
    """The :class:`RegimeLibrary` of a parsed file ``where``; :class:`~artrack.errors.LibraryError` naming it."""
    from ...io._reading import shorten

    version = d.get("format_version")
    if not isinstance(version, int) or isinstance(version, bool) or version != REGIMES_VERSION:
        raise LibraryError(f"{where}: regimes format version {shorten(version)}, this artrack reads "
                           f"{REGIMES_VERSION} — rebuild it with `artrack learn --regimes`")
    s = d.get("switching", SWITCHING)
    if isinstance(s, bool) or not isinstance(s, (int, float)) or not (0 <= s <= 1):
        raise LibraryError(f"{where}: \"switching\" must be a probability, got {shorten(s)}")
    choice = d.get("choice", "clouds")
    if choice not in CHOICES:
        raise LibraryError(f"{where}: \"choice\" must be one of {', '.join(CHOICES)}, got {shorten(choice)}")
    libs = {k: _validate(d.get(k), f"{where} ({k} regime)") for k in REGIMES}
    try:
        return RegimeLibrary(libs["moving"], libs["standing"], float(s), where, choice)
    except ArgumentError as e:
        raise LibraryError(f"{where}: {e}") from None


def default_regimes() -> RegimeLibrary:
    """The two-regime library bundled with artrack (the shared Bandai Namco and CMU clips)."""
    if not DEFAULT_REGIMES_PATH.is_file():
        raise LibraryError(f"{DEFAULT_REGIMES_PATH}: the bundled two-regime library is missing from this "
                           f"installation")
    return regimes_from_json(read_library_json(DEFAULT_REGIMES_PATH), str(DEFAULT_REGIMES_PATH))
