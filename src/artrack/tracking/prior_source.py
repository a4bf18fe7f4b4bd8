"""Where a run's prior comes from: the one function that resolves a prior source, and the prior it gives.

A prior's variances come from a learned library (the bundled two regimes of
motion by default, or a file of ``artrack learn``) or, as in the paper, from a
recording's own ground truth (the tracked clip, or another one).
:func:`resolve_prior_source` is the single place where a
:class:`~.config.TrackConfig`'s ``library``, ``dynamics`` and ``per_limb``
(and an explicit clip or library given by a caller) become a source;
the command line, the Python API, the sweep and the study all use it.
"""

from __future__ import annotations

from ..errors import ArgumentError, short
from ..priors.library.files import resolve_library
from .clip import Clip
from .config import PRIOR_NAMES

__all__ = ["resolve_prior_source", "resolve_library", "learn_prior"]


def resolve_prior_source(config, *, learn_from=None, library=None, dynamics=None, clip=None):
    """``(learn_from, library, dynamics)`` of a run.

    ``learn_from`` (a :class:`~.clip.Clip` to learn from) or ``library`` (a library object, a path or
    ``"default"``), when given, override ``config.library``; ``dynamics`` overrides ``config.dynamics``.
    ``config.library == "clip"`` learns from ``clip`` (the tracked one: the paper's protocol; None
    means the tracked clip itself). Otherwise the library is resolved (``per_limb`` wraps a pooled one in
    per-limb spread) and ``dynamics`` is the given one, or None: the library's own choice (each regime's
    for the two-regime library, the library's constant velocity for the others).
    """
    from ..priors.library.per_limb import PerLimbLibrary
    from ..priors.library.pooled import DEFAULT_DYNAMICS, PriorLibrary
    from ..priors.library.regimes import RegimeLibrary

    dynamics = config.dynamics if dynamics is None else dynamics
    if learn_from is not None and library is not None:
        raise ArgumentError("give either a library or a clip to learn from, not both")
    if learn_from is None and library is None and config.library == "clip":
        learn_from = clip
        if learn_from is None:
            return None, None, "random-walk"
    if learn_from is not None:
        if config.per_limb:
            raise ArgumentError("per_limb (--limb-spread per-limb) is for library priors, not a prior learned from a clip")
        if dynamics not in (None, "random-walk"):
            raise ArgumentError(f"dynamics {dynamics!r} needs a prior library (learning from a clip gives the "
                                f"paper's random walk)")
        return learn_from, None, "random-walk"
    if library is None:
        if config.per_limb is not None and config.library == "default":
            library = resolve_library(_pooled_default())
        else:
            library = config.library
    library = resolve_library(library)
    if config.per_limb:
        if isinstance(library, RegimeLibrary):
            raise ArgumentError("per_limb (--limb-spread per-limb) is for a pooled library; a regime library chooses its own "
                                "spread")
        if not isinstance(library, PriorLibrary):
            raise ArgumentError(f"per_limb (--limb-spread per-limb) needs a pooled prior library; {config.library} is a "
                                f"mixture or regime library")
        library = PerLimbLibrary(library)
    if dynamics is None and not isinstance(library, RegimeLibrary):
        dynamics = DEFAULT_DYNAMICS
    return None, library, dynamics


def _pooled_default():
    from ..priors.library.files import default_prior_library

    return default_prior_library("pooled")


def learn_prior(name: str, clip: Clip, *, solver: str | None = None, scale: dict | None = None,
                learn_from: Clip | None = None, library=None, dynamics: str = "random-walk"):
    """The prior ``name`` with variances learned from ``learn_from`` (default: the clip itself).

    With ``library`` (a :class:`~artrack.priors.library.pooled.PriorLibrary`, a path, or ``"default"`` for
    the bundled one) the prior comes from the library instead, for the clip's model and frame time, with
    ``dynamics`` "random-walk" or "constant-velocity". Learning from a clip is always the random walk.
    """
    from .. import priors

    if library is not None:
        if learn_from is not None:
            raise ArgumentError("give either a library or a clip to learn from, not both")
        return resolve_library(library).make_prior(name, clip.model, solver=solver, scale=scale or None,
                                                   dynamics=dynamics, frame_time=clip.frame_time)
    if dynamics != "random-walk":
        raise ArgumentError(f"dynamics {dynamics!r} needs a prior library (learning from a clip gives the "
                            f"paper's random walk)")
    src = clip if learn_from is None else learn_from
    if name not in PRIOR_NAMES:
        raise ArgumentError(f"prior must be one of {', '.join(PRIOR_NAMES)}, got {short(name)}")
    scale = dict(scale or {})
    if name == "angular":
        if src.model.dof_names != clip.model.dof_names:
            raise ArgumentError("the clip to learn from has a different model")
        return priors.AngularPrior.from_angles(clip.model, src.theta, scales=scale or None)
    if src.model.end_effector_names != clip.model.end_effector_names:
        raise ArgumentError("the clip to learn from has different end-effectors")
    cls = priors.PRIORS[name]
    kwargs = {"solver": solver} if (name in ("projected", "brownian") and solver) else {}
    return cls.from_positions(clip.model, src.truth, scales=scale or None, **kwargs)
