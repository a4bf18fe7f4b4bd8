"""A mixture of motion models: every particle carries which recording's statistics it moves by.

A single Gaussian learned from many recordings (:func:`~.pooled.fit_library`)
must let every body part move as much as it does in *any* of them, so on a
person who only waves one hand it shakes the whole body: on the shared Bandai
clips, a library pooled from the other clips tracks ``wave-left-hand`` several
times worse than the variances of the clip itself (docs/priors-library.md),
while the library of one other recording (``raise-up-both-hands``) alone
tracks it as well as its own. Which recording fits is not known in advance, so
the filter is left to find out.

:class:`~artrack.priors.state.mixture.MixturePrior` is the multiple-model
(mixed-state) prior that does it: every particle carries a component label,
which switches now and then, and the likelihood selects labels along with
poses (see that module for the model).

:class:`MixtureLibrary` holds one :class:`~.pooled.PriorLibrary` a training
recording (each learned and calibrated on that recording alone) and makes a
:class:`MixturePrior` for any tracking skeleton; :func:`fit_mixture` learns one
from recordings, :func:`save_mixture` / :func:`load_prior_library` store it
(JSON, format ``artrack-prior-mixture``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


from ...core.skeleton import Skeleton
from ...errors import ArgumentError, LibraryError
from ..state.mixture import SWITCHING, MixturePrior
from .pooled import PriorLibrary, _to_json, _validate, fit_library, prepare_training, read_library_json

__all__ = ["MixtureLibrary", "fit_mixture", "save_mixture", "mixture_from_json", "default_mixture", "MIXTURE_FORMAT",
           "DEFAULT_MIXTURE_PATH"]

MIXTURE_FORMAT = "artrack-prior-mixture"
MIXTURE_VERSION = 1
#: the bundled mixture: one component for each shared clip (``make library`` rebuilds it; see its provenance)
DEFAULT_MIXTURE_PATH = Path(__file__).with_name("data") / "default-mixture.json"


@dataclass(frozen=True, eq=False)
class MixtureLibrary:
    """One :class:`~.pooled.PriorLibrary` a training recording; :meth:`make_prior` gives a :class:`MixturePrior`."""

    components: tuple
    switching: float = SWITCHING
    path: str | None = field(default=None, compare=False)

    def __post_init__(self):
        comps = tuple(self.components)
        if not comps or not all(isinstance(c, PriorLibrary) for c in comps):
            raise ArgumentError("a mixture library needs one or more PriorLibrary components")
        object.__setattr__(self, "components", comps)

    @property
    def frame_time(self) -> float:
        return self.components[0].frame_time

    @property
    def n_clips(self) -> int:
        return sum(c.n_clips for c in self.components)

    @property
    def clip_names(self) -> tuple:
        return tuple(", ".join(map(str, c.provenance.get("clips", ["?"]))) for c in self.components)

    @property
    def source(self) -> str:
        """What ``metrics.json`` records as ``prior_source``."""
        bundled = self.path is not None and Path(self.path).resolve() == DEFAULT_MIXTURE_PATH.resolve()
        version = self.components[0].provenance.get("artrack_version", "?")
        label = f"artrack-{version}" if bundled or self.path is None else str(self.path)
        return f"mixture:{label} ({len(self.components)} components, {self.n_clips} clips)"

    def check_model(self, model: Skeleton) -> None:
        for c in self.components:
            c.check_model(model)

    @property
    def trunk_prior(self):
        """The components' :class:`~.trunk.TrunkPrior` s pooled by their frames, or None."""
        from ..trunk import pool_trunks

        return pool_trunks([c.trunk_prior for c in self.components])

    def uncalibrated(self) -> MixtureLibrary:
        return MixtureLibrary(tuple(c.uncalibrated() for c in self.components), self.switching, self.path)

    def make_prior(self, name: str, model: Skeleton, *, dynamics: str = "random-walk", frame_time=None, **kw):
        """A :class:`MixturePrior` of every component's prior ``name`` for ``model`` (keywords as
        :meth:`PriorLibrary.make_prior`); the switching probability is scaled to the frame time."""
        comps = [c.make_prior(name, model, dynamics=dynamics, frame_time=frame_time, **kw) for c in self.components]
        r = 1.0 if frame_time is None else float(frame_time) / self.frame_time
        return MixturePrior(comps, switching=min(1.0, self.switching * r), names=self.clip_names)


def fit_mixture(motions, *, names=None, calibrate: bool = True, attribution=(), switching: float = SWITCHING,
                progress=None, **kw) -> MixtureLibrary:
    """A :class:`MixtureLibrary` with one component a recording, each learned (and calibrated) on it alone.

    ``motions`` are :class:`~artrack.core.motion.Motion` or already prepared
    :class:`~.pooled.TrainingClip` (keywords go to :func:`~.pooled.fit_library`).
    """
    motions = list(motions)
    if not motions:
        raise ArgumentError("a mixture library needs at least one recording")
    if names is not None and len(names) != len(motions):
        raise ArgumentError(f"names must have one entry a motion ({len(motions)}), got {len(names)}")
    comps = []
    for i, m in enumerate(motions):
        clip = m if hasattr(m, "stature") else prepare_training(m, None if names is None else names[i])
        comps.append(fit_library([clip], calibrate=calibrate, attribution=attribution, **kw))
        if progress is not None:
            progress(i + 1, len(motions))
    return MixtureLibrary(tuple(comps), switching)


def save_mixture(lib: MixtureLibrary, path) -> None:
    """Write ``lib`` as JSON (atomically)."""
    from ...io._json import write_json

    if not isinstance(lib, MixtureLibrary):
        raise TypeError(f"lib must be a MixtureLibrary, got {type(lib).__name__}")
    write_json(path, {"format": MIXTURE_FORMAT, "format_version": MIXTURE_VERSION, "switching": lib.switching,
                      "components": [_to_json(c) for c in lib.components]})


def mixture_from_json(d: dict, where: str) -> MixtureLibrary:
    """A :class:`MixtureLibrary` from its parsed JSON (format ``artrack-prior-mixture``); ``where`` names the file."""
    from ...io._reading import shorten

    version = d.get("format_version")
    if not isinstance(version, int) or isinstance(version, bool) or version != MIXTURE_VERSION:
        raise LibraryError(f"{where}: mixture format version {shorten(version)}, this artrack reads "
                           f"{MIXTURE_VERSION} — rebuild it with `artrack learn --mixture`")
    comps = d.get("components")
    if not isinstance(comps, list) or not comps:
        raise LibraryError(f"{where}: \"components\" must be a non-empty list of libraries")
    s = d.get("switching", SWITCHING)
    if isinstance(s, bool) or not isinstance(s, (int, float)) or not (0 <= s <= 1):
        raise LibraryError(f"{where}: \"switching\" must be a probability, got {shorten(s)}")
    libs = tuple(_validate(c, f"{where} (component {i})") for i, c in enumerate(comps))
    names = {(c.dof_names, c.end_effector_names) for c in libs}
    if len(names) != 1:
        raise LibraryError(f"{where}: the components were learned on different skeletons")
    return MixtureLibrary(libs, float(s), where)


def default_mixture() -> MixtureLibrary:
    """The mixture bundled with artrack: one component for each shared Bandai Namco and CMU clip."""
    if not DEFAULT_MIXTURE_PATH.is_file():
        raise LibraryError(f"{DEFAULT_MIXTURE_PATH}: the bundled prior mixture is missing from this installation")
    where = str(DEFAULT_MIXTURE_PATH)
    return mixture_from_json(read_library_json(DEFAULT_MIXTURE_PATH), where)
