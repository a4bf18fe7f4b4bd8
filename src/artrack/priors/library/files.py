"""Prior libraries by file and by name: every library format read from one function, and the bundled default.

:func:`load_prior_library` reads a pooled library, a mixture or a two-regime library by its ``format``;
:func:`default_prior_library` gives the bundled source of a kind; :func:`resolve_library` is the one place
where a prior source given as an object, a path or ``"default"`` becomes a library (the command line,
the Python API, the sweep and the study all call it).
"""

from __future__ import annotations

import os
from dataclasses import replace

from ...errors import ArgumentError, LibraryError
from .mixture import MIXTURE_FORMAT, MixtureLibrary, default_mixture, mixture_from_json
from .per_limb import PerLimbLibrary
from .pooled import FORMAT as LIBRARY_FORMAT
from .pooled import PriorLibrary, _validate, default_library, read_library_json
from .regimes import REGIMES_FORMAT, RegimeLibrary, default_regimes, regimes_from_json

__all__ = ["load_prior_library", "default_prior_library", "resolve_library", "DEFAULT_KIND", "KINDS", "LIBRARIES"]

#: every kind of prior library a run can take
LIBRARIES = (PriorLibrary, MixtureLibrary, PerLimbLibrary, RegimeLibrary)


def load_prior_library(path):
    """A :class:`~.pooled.PriorLibrary`, a :class:`~.mixture.MixtureLibrary` or a :class:`~.regimes.RegimeLibrary`
    from its JSON file (by its ``format``); :class:`~artrack.errors.LibraryError` naming the file otherwise."""
    where = str(path)
    d = read_library_json(path)
    fmt = d.get("format") if isinstance(d, dict) else None
    if fmt == LIBRARY_FORMAT:
        return replace(_validate(d, where), path=where)
    if fmt == REGIMES_FORMAT:
        return regimes_from_json(d, where)
    if fmt == MIXTURE_FORMAT:
        return mixture_from_json(d, where)
    raise LibraryError(f"{where}: not an artrack prior library (\"format\" is none of {LIBRARY_FORMAT!r}, "
                       f"{MIXTURE_FORMAT!r} and {REGIMES_FORMAT!r})")


#: what ``artrack track`` uses when given no prior source: "regimes" (:func:`~.regimes.default_regimes`: a
#: moving and a standing library, the regime chosen from the clouds' speed), "pooled"
#: (:func:`~.pooled.default_library`), "mixture" (:func:`default_mixture`) or "per-limb" (the pooled library
#: with per-particle, per-limb spread, :class:`~.limbscale.PerLimbLibrary`). The two regimes (:mod:`.regimes`)
#: are the default: leave-one-clip-out on the shared clips they track a person in place (the in-place
#: stretches' library with per-limb spread and the random walk) and a walker (the legs' velocity) better than
#: the pooled library. The recording mixture and the per-limb spread on the pooled library each win on some
#: clips and lose on others, so they are options (``--library mixture.json``, ``--limb-spread per-limb``);
#: the measurements are in docs/priors-library.md.
DEFAULT_KIND = "regimes"
KINDS = ("pooled", "mixture", "per-limb", "regimes")


def default_prior_library(kind: str | None = None):
    """The bundled prior source of ``kind`` (default :data:`DEFAULT_KIND`), what ``artrack track`` uses."""
    kind = DEFAULT_KIND if kind is None else kind
    if kind not in KINDS:
        raise ArgumentError(f"prior library kind must be one of {', '.join(KINDS)}, got {kind!r}")
    if kind == "mixture":
        return default_mixture()
    if kind == "regimes":
        return default_regimes()
    if kind == "per-limb":
        return PerLimbLibrary(default_library())
    return default_library()


def resolve_library(library):
    """A prior library from itself (any of :data:`LIBRARIES`), a path, or ``"default"`` (the bundled source of
    :data:`DEFAULT_KIND`)."""
    if isinstance(library, LIBRARIES):
        return library
    if isinstance(library, str) and library == "default":
        return default_prior_library()
    if isinstance(library, (str, os.PathLike)):
        return load_prior_library(library)
    raise TypeError(f"library must be a prior library, a path or 'default', got {type(library).__name__}")
