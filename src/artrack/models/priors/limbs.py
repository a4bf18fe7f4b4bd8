"""A per-limb mixture of one library: each particle carries, for each limb, whether that limb is still or moving.

A library pooled over many recordings (:mod:`.library`) lets every body part
move as much as it does in any of them. A person who waves one hand moves
that arm as in a wave and the rest of the body hardly at all: on the shared
Bandai clips the still parts' one-frame second moments are 1–10 % of the
pooled library's (issue 11's note), and tracking with the pooled spread on
every limb costs 3–5×. Which limbs move is not known in advance, and changes
as the person does; the filter can find out, as the multiple-model prior of
:mod:`.mixture` lets it find which recording fits, but per limb rather than
per recording, so that a motion no recording has (this arm waving, that one
still, the legs walking) is one of the combinations.

:func:`limb_mixture` builds a :class:`~.mixture.MixturePrior` whose components
are the product of two LEVELS for each of the limb GROUPS (:data:`GROUPS`:
the body — pelvis, spine, head and legs —, the left arm, the right arm):

* moving: the library's (calibrated) prior for that limb, and for the body the
  library's dynamics (a constant-velocity root when the library's default is);
* still: the library's standard deviations × :data:`STILL_FACTOR` on that
  limb's points (spatial priors) or DoFs (angular prior), and for the body the
  random walk (no root velocity: the velocities are held at zero).

Every particle starts with a label spread evenly over the 2³ = 8 components
and switches with the mixture's probability a frame; the likelihood selects
labels with their particles. The levels are a modelling choice (a factor of 4
in std, 16 in variance, the order of the still limbs' shortfall), not fitted
to any clip.
"""

from __future__ import annotations

import itertools

import numpy as np

from ...errors import ArgumentError
from .dynamics import ConstantVelocityPrior
from .mixture import SWITCHING, MixturePrior

__all__ = ["GROUPS", "STILL_FACTOR", "limb_mixture", "group_scales", "LimbMixtureLibrary"]

#: limb groups: name -> point names (end-effectors for the spatial priors; points with DoFs for the angular)
GROUPS = {
    "body": ("pelvis", "spine", "neck", "head", "l_hip", "l_knee", "l_ankle", "r_hip", "r_knee", "r_ankle"),
    "left arm": ("l_shoulder", "l_elbow", "l_wrist"),
    "right arm": ("r_shoulder", "r_elbow", "r_wrist"),
}
#: std factor of a still limb against the library's
STILL_FACTOR = 0.25


def group_scales(model, name: str, still, factor: float = STILL_FACTOR) -> dict:
    """``{point name: factor}`` for the prior ``name`` on ``model`` with the groups in ``still`` still."""
    known = set(model.end_effector_names) if name != "angular" else \
        {n.rsplit(".", 1)[0] for n in model.dof_names}
    out = {}
    for g in still:
        if g not in GROUPS:
            raise ArgumentError(f"unknown limb group {g!r}; choose from {list(GROUPS)}")
        out.update({p: factor for p in GROUPS[g] if p in known})
    return out


def _still_dynamics(prior):
    """The same prior with its velocity held at zero (a random walk in the mixture's second-order state)."""
    if not isinstance(prior, ConstantVelocityPrior):
        return prior
    z = np.zeros(prior.dofs.shape)
    return ConstantVelocityPrior(prior.base, prior.dofs, z, z, z)


def limb_mixture(lib, name: str, model, *, dynamics: str = "random-walk", frame_time=None,
                 factor: float = STILL_FACTOR, switching: float = SWITCHING, **kw) -> MixturePrior:
    """The per-limb mixture of ``lib``'s prior ``name`` for ``model`` (see the module docstring).

    ``lib`` is a :class:`~.library.PriorLibrary`; keywords go to its ``make_prior``.
    """
    if not (np.isfinite(factor) and 0 < factor <= 1):
        raise ArgumentError(f"the still limbs' factor must be in (0, 1], got {factor!r}")
    comps, names = [], []
    extra = dict(kw.pop("scale", None) or {})
    for still_mask in itertools.product((False, True), repeat=len(GROUPS)):
        still = [g for g, s in zip(GROUPS, still_mask) if s]
        scale = group_scales(model, name, still, factor)
        for k, v in extra.items():
            scale[k] = scale.get(k, 1.0) * v
        p = lib.make_prior(name, model, dynamics=dynamics, frame_time=frame_time, scale=scale or None, **kw)
        if "body" in still:
            p = _still_dynamics(p)
        comps.append(p)
        names.append("still: " + (", ".join(still) if still else "none"))
    r = 1.0 if frame_time is None else float(frame_time) / lib.frame_time
    return MixturePrior(comps, switching=min(1.0, switching * r), names=names)


class LimbMixtureLibrary:
    """A :class:`~.library.PriorLibrary` whose priors are per-limb mixtures (:func:`limb_mixture`).

    It stands where a library does (``artrack track``, :func:`artrack.experiments.run.run_tracking`'s
    ``library``): ``make_prior``, ``source``, ``check_model``, ``uncalibrated``, ``frame_time``.
    """

    def __init__(self, library, factor: float = STILL_FACTOR, switching: float = SWITCHING):
        from .library import PriorLibrary

        if not isinstance(library, PriorLibrary):
            raise TypeError(f"library must be a PriorLibrary, got {type(library).__name__}")
        if not (np.isfinite(factor) and 0 < factor <= 1):
            raise ArgumentError(f"the still limbs' factor must be in (0, 1], got {factor!r}")
        self.library, self.factor, self.switching = library, float(factor), float(switching)

    def __repr__(self):
        return f"LimbMixtureLibrary({self.library.source!r}, factor={self.factor:g})"

    @property
    def frame_time(self) -> float:
        return self.library.frame_time

    @property
    def n_clips(self) -> int:
        return self.library.n_clips

    @property
    def path(self):
        return self.library.path

    @property
    def source(self) -> str:
        """What ``metrics.json`` records as ``prior_source``: the library's, marked per-limb."""
        return f"limbs:{self.library.source.split(':', 1)[1]}"

    def check_model(self, model) -> None:
        self.library.check_model(model)

    def uncalibrated(self) -> LimbMixtureLibrary:
        return LimbMixtureLibrary(self.library.uncalibrated(), self.factor, self.switching)

    def make_prior(self, name: str, model, *, dynamics: str = "random-walk", frame_time=None, **kw):
        """The per-limb :class:`~.mixture.MixturePrior` of the library's prior ``name`` (keywords as
        :meth:`~.library.PriorLibrary.make_prior`)."""
        return limb_mixture(self.library, name, model, dynamics=dynamics, frame_time=frame_time,
                            factor=self.factor, switching=self.switching, **kw)
