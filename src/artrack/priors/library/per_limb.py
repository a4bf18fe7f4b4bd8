"""A pooled library whose priors carry per-particle, per-limb spread (:class:`~..state.limbscale.LimbScalePrior`)."""

from __future__ import annotations

from ..state.dynamics import ConstantVelocityPrior
from ..state.limbscale import LimbScalePrior
from .pooled import PriorLibrary

__all__ = ["limb_scale_prior", "PerLimbLibrary"]


def limb_scale_prior(lib, name: str, model, *, dynamics: str = "random-walk", frame_time=None,
                     settings: dict | None = None, **kw):
    """The :class:`LimbScalePrior` of a library's prior ``name`` (``settings``: its keywords; the others
    go to the library's ``make_prior``)."""
    p = lib.make_prior(name, model, dynamics=dynamics, frame_time=frame_time, **kw)
    ft = lib.frame_time if frame_time is None else float(frame_time)
    if isinstance(p, ConstantVelocityPrior):
        return LimbScalePrior(p.base, p, ft, **(settings or {}))
    return LimbScalePrior(p, None, ft, **(settings or {}))


class PerLimbLibrary:
    """A :class:`~.pooled.PriorLibrary` whose priors are :class:`LimbScalePrior` s (uncalibrated: see below).

    It stands where a library does (``artrack track --limb-spread per-limb``, :func:`artrack.tracking.run.run_tracking`'s
    ``library``): ``make_prior``, ``source``, ``check_model``, ``uncalibrated``, ``frame_time``.

    The library's variances are used UNCALIBRATED: the calibration's global factor and per-point
    corrections (:mod:`.calibration`) match the pooled spread of all the training recordings, and the
    per-limb factors take over that role: leave-one-clip-out, the wrapped prior with a standing subject's
    own per-limb magnitudes tracks as well as the clip's own variances uncalibrated, and worse with the
    calibration (docs/priors-library.md, "Per-limb spread and adaptive variances").
    """

    def __init__(self, library, *, calibrated: bool = False, **settings):
        if not isinstance(library, PriorLibrary):
            raise TypeError(f"library must be a PriorLibrary, got {type(library).__name__}")
        self.library = library
        self.calibrated = bool(calibrated)  # the library's calibration under the factors (default: not)
        self.settings = dict(settings)  # LimbScalePrior's keywords, checked when a prior is made

    def __repr__(self):
        return f"PerLimbLibrary({self.library.source!r})"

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
        return f"per-limb:{self.library.source.split(':', 1)[1]}"

    def check_model(self, model) -> None:
        self.library.check_model(model)

    @property
    def trunk_prior(self):
        """The library's :class:`~.trunk.TrunkPrior`, or None."""
        return self.library.trunk_prior

    def uncalibrated(self) -> PerLimbLibrary:
        return self

    def make_prior(self, name: str, model, *, dynamics: str = "random-walk", frame_time=None, **kw):
        """The :class:`LimbScalePrior` of the library's prior ``name`` (keywords as
        :meth:`~.pooled.PriorLibrary.make_prior`, except ``calibrated``)."""
        kw.pop("calibrated", None)
        return limb_scale_prior(self.library, name, model, dynamics=dynamics, frame_time=frame_time,
                                calibrated=self.calibrated, settings=self.settings, **kw)
