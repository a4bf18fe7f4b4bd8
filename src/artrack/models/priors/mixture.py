"""A mixture of motion models: every particle carries which recording's statistics it moves by.

A single Gaussian learned from many recordings (:func:`~.library.fit_library`)
must let every body part move as much as it does in *any* of them, so on a
person who only waves one hand it shakes the whole body: on the shared Bandai
clips, a library pooled from the other clips tracks ``wave-left-hand`` 5× worse
than the variances of the clip itself, while the library of one other
recording (``raise-up-both-hands``) alone tracks it as well as its own. Which
recording fits is not known in advance, so the filter is left to find out.

:class:`MixturePrior` is a multiple-model (mixed-state) prior, as in Isard &
Blake's mixed-state CONDENSATION (ECCV 1998) and the interacting-multiple-model
filters of target tracking: the state of particle ``i`` is its pose and a
discrete label ``k_i ∈ {1..K}``; per frame

    k_t^i = k_{t-1}^i            with probability 1 − s
          ~ uniform on the others  with probability s        (``switching``)
    θ_t^i ~ p_{k_t^i}(θ_t | θ_{t-1}^i)                        (component k's prior)

and the likelihood selects labels along with poses (labels are resampled with
their particles). The labels start spread evenly over the components; the
switching probability lets a component that was dropped come back when the
motion changes (a person who stops waving and starts walking). Component
priors may be second order (:class:`~.dynamics.ConstantVelocityPrior`): their
velocities are part of the state and are carried across a switch (all
components move the same root DoFs).

:class:`MixtureLibrary` holds one :class:`~.library.PriorLibrary` a training
recording (each learned and calibrated on that recording alone) and makes a
:class:`MixturePrior` for any tracking skeleton; :func:`fit_mixture` learns one
from recordings, :func:`save_mixture` / :func:`load_prior_library` store it
(JSON, format ``artrack-prior-mixture``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...core.skeleton import Skeleton
from ...errors import ArgumentError, LibraryError
from .base import check_rng, check_state, check_theta_prev
from .library import FORMAT as LIBRARY_FORMAT
from .library import PriorLibrary, _to_json, _validate, fit_library, prepare_training

__all__ = ["MixturePrior", "MixtureLibrary", "fit_mixture", "save_mixture", "load_prior_library",
           "default_mixture", "default_prior_library", "DEFAULT_KIND", "MIXTURE_FORMAT", "SWITCHING", "DEFAULT_MIXTURE_PATH"]

MIXTURE_FORMAT = "artrack-prior-mixture"
MIXTURE_VERSION = 1
#: probability per frame (at 30 Hz) that a particle moves to another component: about once in three seconds,
#: the time scale on which a person changes what they do; a modelling choice, not fitted to any clip
SWITCHING = 0.01
#: the bundled mixture: one component for each shared clip (``make library`` rebuilds it; see its provenance)
DEFAULT_MIXTURE_PATH = Path(__file__).with_name("data") / "default-mixture.json"


class MixturePrior:
    """Per-particle choice among the priors ``components`` (same skeleton); see the module docstring.

    Parameters
    ----------
    components : list of priors (``sample(theta_prev, rng)``; optionally second order with
        ``init_state`` / ``sample_state`` — then all of them, with states of one size)
    switching : probability per frame that a particle's label changes (to a uniformly chosen other one)
    names : a label for each component (for reports)

    State: (N, S + 1) — the components' own state (S columns, 0 for first-order components), then the
    label as a float.
    """

    def __init__(self, components, switching: float = SWITCHING, names=None):
        comps = list(components)
        if not comps:
            raise ArgumentError("a mixture prior needs at least one component")
        self.components = comps
        self.skeleton = comps[0].skeleton
        if not isinstance(self.skeleton, Skeleton):
            raise TypeError(f"components must be priors with a Skeleton, got {type(self.skeleton).__name__}")
        for c in comps[1:]:
            if c.skeleton.dof_names != self.skeleton.dof_names:
                raise ArgumentError("the mixture's components must share one skeleton")
        second = [hasattr(c, "sample_state") for c in comps]
        if any(second) and not all(second):
            raise ArgumentError("the mixture's components must be all first order or all second order")
        self.inner_dim = int(getattr(comps[0], "state_dim", 0)) if all(second) else 0
        if any(int(getattr(c, "state_dim", 0)) != self.inner_dim for c in comps if hasattr(c, "sample_state")):
            raise ArgumentError("the mixture's second-order components must have states of one size")
        self.switching = float(switching)
        if not (0.0 <= self.switching <= 1.0):
            raise ArgumentError(f"switching must be a probability, got {switching!r}")
        self.names = tuple(names) if names is not None else tuple(f"component {k}" for k in range(len(comps)))
        if len(self.names) != len(comps):
            raise ArgumentError(f"names must have one entry a component ({len(comps)}), got {len(self.names)}")
        self.name = comps[0].name
        self.state_dim = self.inner_dim + 1
        self.last_info = None

    def __repr__(self):
        return f"MixturePrior({len(self.components)} × {self.name}, switching={self.switching:g})"

    @property
    def n_components(self) -> int:
        return len(self.components)

    @property
    def variances(self):
        """The components' variances stacked, (K, ·)."""
        return np.stack([np.asarray(c.variances) for c in self.components])

    def labels(self, state) -> np.ndarray:
        """(N,) int: each particle's component, from its state."""
        return np.asarray(state)[:, -1].astype(np.int64)

    def init_state(self, particles, rng: np.random.Generator) -> np.ndarray:
        """Labels spread evenly over the components (in a random order), and each component's initial state."""
        rng = check_rng(rng)
        p = np.asarray(particles, dtype=np.float64).reshape(-1, self.skeleton.n_dof)
        n, K = len(p), self.n_components
        labels = rng.permutation(np.arange(n) % K)
        state = np.zeros((n, self.state_dim))
        state[:, -1] = labels
        if self.inner_dim:
            for k in range(K):
                idx = np.flatnonzero(labels == k)
                if idx.size:
                    state[idx, :-1] = self.components[k].init_state(p[idx], rng)
        return state

    def _switch(self, labels, rng) -> np.ndarray:
        K = self.n_components
        if K == 1 or self.switching == 0:
            return labels
        flip = rng.random(len(labels)) < self.switching
        other = (labels + rng.integers(1, K, len(labels))) % K  # uniform over the K - 1 others
        return np.where(flip, other, labels)

    def sample_state(self, theta_prev, state, rng: np.random.Generator):
        """One step: ``(theta_prev (N, D), state (N, S + 1)) -> (theta (N, D), state)``."""
        rng = check_rng(rng)
        th, single = check_theta_prev(self.skeleton, theta_prev)
        st = check_state(state, len(th), self.state_dim)
        labels = self._switch(self.labels(st), rng)
        out_theta = np.empty_like(th)
        out_state = np.empty_like(st)
        out_state[:, -1] = labels
        for k in np.unique(labels):
            idx = np.flatnonzero(labels == k)
            comp = self.components[k]
            if self.inner_dim:
                t, s = comp.sample_state(th[idx], st[idx, :-1], rng)
                out_state[idx, :-1] = s
            else:
                t = comp.sample(th[idx], rng)
            out_theta[idx] = t
        return (out_theta[0], out_state[0]) if single else (out_theta, out_state)

    def sample(self, theta_prev, rng: np.random.Generator, return_info: bool = False):
        """The first-order interface: each particle moves by a component drawn at random (no state kept)."""
        rng = check_rng(rng)
        th, single = check_theta_prev(self.skeleton, theta_prev)
        labels = rng.integers(0, self.n_components, len(th))
        out = np.empty_like(th)
        for k in np.unique(labels):
            idx = np.flatnonzero(labels == k)
            out[idx] = self.components[k].sample(th[idx], rng)
        out = out[0] if single else out
        return (out, None) if return_info else out


@dataclass(frozen=True, eq=False)
class MixtureLibrary:
    """One :class:`~.library.PriorLibrary` a training recording; :meth:`make_prior` gives a :class:`MixturePrior`."""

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
        from .trunk import pool_trunks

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
    :class:`~.library.TrainingClip` (keywords go to :func:`~.library.fit_library`).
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


def load_prior_library(path):
    """A :class:`~.library.PriorLibrary`, a :class:`MixtureLibrary` or a :class:`~.regimes.RegimeLibrary` from
    its JSON file (by its ``format``);
    :class:`~artrack.errors.LibraryError` naming the file otherwise."""
    where = str(path)
    try:
        d = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as e:
        raise LibraryError(f"{where}: cannot read the prior library ({e.strerror or e})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise LibraryError(f"{where}: not valid JSON ({e})") from None
    if isinstance(d, dict) and d.get("format") == LIBRARY_FORMAT:
        from dataclasses import replace
        return replace(_validate(d, where), path=where)
    from .regimes import REGIMES_FORMAT, regimes_from_json

    if isinstance(d, dict) and d.get("format") == REGIMES_FORMAT:
        return regimes_from_json(d, where)
    if not isinstance(d, dict) or d.get("format") != MIXTURE_FORMAT:
        raise LibraryError(f"{where}: not an artrack prior library (\"format\" is none of {LIBRARY_FORMAT!r}, "
                           f"{MIXTURE_FORMAT!r} and {REGIMES_FORMAT!r})")
    if d.get("format_version") != MIXTURE_VERSION:
        raise LibraryError(f"{where}: mixture format version {d.get('format_version')!r}, this artrack reads "
                           f"{MIXTURE_VERSION} — rebuild it with `artrack learn --mixture`")
    comps = d.get("components")
    if not isinstance(comps, list) or not comps:
        raise LibraryError(f"{where}: \"components\" must be a non-empty list of libraries")
    s = d.get("switching", SWITCHING)
    if isinstance(s, bool) or not isinstance(s, (int, float)) or not (0 <= s <= 1):
        raise LibraryError(f"{where}: \"switching\" must be a probability, got {s!r}")
    libs = tuple(_validate(c, f"{where} (component {i})") for i, c in enumerate(comps))
    names = {(c.dof_names, c.end_effector_names) for c in libs}
    if len(names) != 1:
        raise LibraryError(f"{where}: the components were learned on different skeletons")
    return MixtureLibrary(libs, float(s), where)


def default_mixture() -> MixtureLibrary:
    """The mixture bundled with artrack: one component for each shared Bandai Namco and CMU clip."""
    if not DEFAULT_MIXTURE_PATH.is_file():
        raise LibraryError(f"{DEFAULT_MIXTURE_PATH}: the bundled prior mixture is missing from this installation")
    return load_prior_library(DEFAULT_MIXTURE_PATH)


#: what ``artrack track`` uses when given no prior source: "regimes" (:func:`~.regimes.default_regimes`: a
#: moving and a standing library, the regime chosen from the clouds' speed), "pooled"
#: (:func:`~.library.default_library`), "mixture" (:func:`default_mixture`) or "per-limb" (the pooled library
#: with per-particle, per-limb spread, :class:`~.limbscale.PerLimbLibrary`). Measured leave-one-clip-out on the
#: shared clips (angular prior, constant velocity, 250 particles, 40 frames, one seed) the recording mixture
#: wins on 4 clips (wave-both-hands 3.6 vs 8.9 cm, wave-left-hand, kick, punch), loses on 4 (walk-turn-left 21.4
#: vs 10.8 cm, bow, raise-up-both-hands, bye) and ties on 2: not a better default, so it is an option
#: (--priors). The per-limb spread on the pooled library (all three priors, constant velocity, 250 particles,
#: 40 frames, seeds 0 and 1) lowers the mean E of the standing clips from 8.8 to 6.2 cm and of run from 36-49
#: to 15-18 cm, but is worse on walk (12.7-14.8 against 11.6-12.1 cm), walk-turn-left (angular 18.6 against
#: 9.9 cm) and bow: an option (--per-limb) too.
#: The two regimes (:mod:`.regimes`) are the default: a person in place gets the in-place stretches' library
#: with per-limb spread and the random walk (leave-one-clip-out on the seven shared clips of a person in
#: place, 250 particles, 40 frames, seeds 0 and 1: mean E 4.9 cm projected, 5.3 tangent, 6.8 angular, against
#: 9.0, 9.0 and 8.4 pooled), a walker the legs' velocity (projected prior, 500 particles, whole clips: run from
#: 40.6 to 9.8-12.0 cm, walk-turn-left from 15.0 to 10.1-13.1 cm)
DEFAULT_KIND = "regimes"
KINDS = ("pooled", "mixture", "per-limb", "regimes")


def default_prior_library(kind: str | None = None):
    """The bundled prior source of ``kind`` (default :data:`DEFAULT_KIND`), what ``artrack track`` uses."""
    from .library import default_library

    kind = DEFAULT_KIND if kind is None else kind
    if kind not in KINDS:
        raise ArgumentError(f"prior library kind must be one of {', '.join(KINDS)}, got {kind!r}")
    if kind == "mixture":
        return default_mixture()
    if kind == "regimes":
        from .regimes import default_regimes

        return default_regimes()
    if kind == "per-limb":
        from .limbscale import PerLimbLibrary
        return PerLimbLibrary(default_library())
    return default_library()
