"""Two motion regimes, moving and standing: chosen at the start from the subject's speed, or per particle.

A library whose constant-velocity model moves the legs' DoFs too
(``fit_library(velocity="legs")``) follows a walker's swinging legs; one whose
velocity is on the root alone (``velocity="root"``, the limbs as a random walk
about the root's predicted motion) suits a person standing in place, whose
legs barely move and whose arms reverse. Measured (projected prior, 500
particles, libraries without the tracked clip, one layer, seed 0): the legs'
velocity takes the run from 17.7 to 9.8 cm and walk-turn-left from 14.4 to
10.1 cm, but punch from 8.5 to 12.1 cm. Which regime a person is in is not
known in advance.

:class:`RegimeLibrary` holds both libraries (one file, format
:data:`REGIMES_FORMAT`, ``artrack learn --velocity regimes``). Its
:attr:`~RegimeLibrary.choice` says how a tracker picks the regime:

* ``"start"`` (the default): once, before the first step, from the root's
  horizontal speed at the start — the posterior mean of the two-point
  differencing of :mod:`.start` (the first two clouds' displacement weighed
  against the library's velocity spread, so that noisy or sparse clouds count
  for little): "moving" from :data:`WALKING_SPEED` (0.3 m/s) up, else
  "standing" (:meth:`RegimeLibrary.at_start`;
  :func:`artrack.experiments.run.run_tracking` records ``metrics["regime"]``).
  A person who starts walking later keeps the standing regime's root velocity,
  which follows a walk, without the legs' velocity.
* ``"mixture"``: a :class:`~.mixture.MixturePrior` of both, which the filter
  selects between particle by particle (labels resampled with their particles,
  switching with :data:`~.mixture.SWITCHING` a frame), an interacting multiple
  model. "moving" is the legs library's prior; "standing" is the root
  library's prior with the same velocity columns, so that a particle keeps its
  root velocity across a switch — on the root DoFs the root library's damping,
  spread and noise, on the legs' DoFs damping 0, spread 0 and noise 0 (the
  legs' velocity is dropped on the first standing step).
  :meth:`RegimeLibrary.make_prior` gives it. Measured (one layer, seed 0) it
  is worse than the choice at the start on four of six clips (walk-turn-left
  14.2 against 10.1 cm, run 12.3 against 9.8, punch 10.6 against 8.5,
  wave-left-hand 12.6 against 9.5) and better on two (walk 12.7 against 13.2,
  131_01 6.1 against 7.9). A likely reason, not tested:
  half the particles move by the wrong regime, and with a mean ESS of 2-26
  of 500 the selection is greedy: the regime that fits one frame best wins
  rather than the one that fits the motion.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...core.skeleton import TRANSLATION, Skeleton
from ...errors import ArgumentError, LibraryError
from .dynamics import ConstantVelocityPrior
from .library import PriorLibrary, _to_json, _validate
from .mixture import SWITCHING, MixturePrior

__all__ = ["RegimeLibrary", "standing_component", "start_speed", "fit_regimes", "CHOICES", "WALKING_SPEED", "save_regimes", "regimes_from_json",
           "default_regimes", "REGIMES", "REGIMES_FORMAT", "DEFAULT_REGIMES_PATH"]

#: the components' names, in the mixture's order
REGIMES = ("moving", "standing")
REGIMES_FORMAT = "artrack-prior-regimes"
REGIMES_VERSION = 1
#: how a tracker picks the regime: "start" (once, from the root's speed over the first two clouds) or
#: "mixture" (per particle and frame, the filter's choice)
CHOICES = ("start", "mixture")
#: root speed (m/s) from which the subject is taken to move: between a standing person's sway (under
#: 0.1 m/s) and the slowest walking (about 0.5 m/s); the stranger path's threshold
#: (:data:`artrack.experiments.stranger.WALKING_SPEED`), not fitted to any clip
WALKING_SPEED = 0.3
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
    choice: str = "start"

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
        return self.standing.n_clips

    @property
    def source(self) -> str:
        """What ``metrics.json`` records as ``prior_source``."""
        bundled = self.path is not None and Path(self.path).resolve() == DEFAULT_REGIMES_PATH.resolve()
        version = self.standing.provenance.get("artrack_version", "?")
        label = f"artrack-{version}" if bundled or self.path is None else str(self.path)
        return f"regimes:{label} (moving and standing, {self.n_clips} clips)"

    def uncalibrated(self) -> RegimeLibrary:
        return RegimeLibrary(self.moving.uncalibrated(), self.standing.uncalibrated(), self.switching, self.path,
                             self.choice)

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

    def make_prior(self, name: str, model: Skeleton, *, dynamics: str = "random-walk", **kw):
        """The two-regime prior ``name`` for ``model`` (keywords as :meth:`PriorLibrary.make_prior`): the
        mixture of both regimes, whatever :attr:`choice` (a tracker that chooses at the start asks
        :meth:`at_start` and :meth:`regime` first; see :func:`artrack.experiments.run.run_tracking`)."""
        if dynamics == "random-walk":
            return self.standing.make_prior(name, model, dynamics=dynamics, **kw)
        if kw.get("adaptive"):
            raise ArgumentError("the two-regime prior does not adapt (give adaptive=False)")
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
    from .start import _update, cloud_step

    step = cloud_step(points0, points1)
    if step is None:
        return None
    v = _update(cv, np.zeros((1, cv.state_dim)), step[0], step[1], np.array([0.0, 1.0, 0.0]))[0]
    model = cv.skeleton
    root = int(np.flatnonzero(np.asarray(model.parents) < 0)[0])
    moved = np.zeros(3)
    for j, dof in enumerate(cv.dofs):
        if model.dof_joint[dof] == root and model.dof_kind[dof] == TRANSLATION:
            moved += v[j] * np.asarray(model.dof_axis[dof], dtype=np.float64)
    return float(np.hypot(moved[0], moved[2]) / float(frame_time))


def fit_regimes(clips, *, switching: float = SWITCHING, **kw) -> RegimeLibrary:
    """Both regimes from the same recordings: :func:`~.library.fit_library` with ``velocity="legs"``
    (moving) and ``velocity="root"`` (standing); keywords go to both."""
    from .library import fit_library

    if "velocity" in kw:
        raise ArgumentError("fit_regimes chooses each regime's velocity scope itself (legs, root)")
    return RegimeLibrary(fit_library(clips, velocity="legs", **kw), fit_library(clips, velocity="root", **kw),
                         switching)


def save_regimes(lib: RegimeLibrary, path) -> None:
    """Write ``lib`` as JSON (atomically), format :data:`REGIMES_FORMAT`."""
    from ...io._json import write_json

    if not isinstance(lib, RegimeLibrary):
        raise TypeError(f"lib must be a RegimeLibrary, got {type(lib).__name__}")
    write_json(path, {"format": REGIMES_FORMAT, "format_version": REGIMES_VERSION, "switching": lib.switching,
                      "moving": _to_json(lib.moving), "standing": _to_json(lib.standing)})


def regimes_from_json(d: dict, where: str) -> RegimeLibrary:
    """The :class:`RegimeLibrary` of a parsed file ``where``; :class:`~artrack.errors.LibraryError` naming it."""
    if d.get("format_version") != REGIMES_VERSION:
        raise LibraryError(f"{where}: regimes format version {d.get('format_version')!r}, this artrack reads "
                           f"{REGIMES_VERSION} — rebuild it with `artrack learn --velocity regimes`")
    s = d.get("switching", SWITCHING)
    if isinstance(s, bool) or not isinstance(s, (int, float)) or not (0 <= s <= 1):
        raise LibraryError(f"{where}: \"switching\" must be a probability, got {s!r}")
    libs = {k: _validate(d.get(k), f"{where} ({k} regime)") for k in REGIMES}
    try:
        return RegimeLibrary(libs["moving"], libs["standing"], float(s), where)
    except ArgumentError as e:
        raise LibraryError(f"{where}: {e}") from None


def default_regimes() -> RegimeLibrary:
    """The two-regime library bundled with artrack (the shared Bandai Namco and CMU clips)."""
    from .mixture import load_prior_library

    if not DEFAULT_REGIMES_PATH.is_file():
        raise LibraryError(f"{DEFAULT_REGIMES_PATH}: the bundled two-regime library is missing from this "
                           f"installation")
    return load_prior_library(DEFAULT_REGIMES_PATH)
