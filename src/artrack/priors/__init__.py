"""The paper's three motion priors p(θ_t | θ_{t-1}), interchangeable by name.

* :class:`AngularPrior` (Eq. 2): a Gaussian on the angles truncated to the box.
* :class:`ProjectedPrior` (Eqs. 4–6): a spatial Gaussian projected onto the reachable poses.
* :class:`TangentPrior` (Eqs. 7–8): a spatial Gaussian in the tangent space, mapped by J⁺.
* :class:`BrownianPrior` (the paper's Sec. 7 future work): a geodesic random walk on the pose
  manifold, of which the two spatial priors are approximations.

:mod:`.state` gives any of them per-particle state (a velocity, per-limb spread,
a regime label); :mod:`.library` holds their variances learned from many
recordings (the bundled library, its calibration, the regimes of motion). The
paper's priors here import neither (an import-linter contract).

All follow :class:`~.base.Prior`: ``sample(theta_prev (N, D), rng) -> (N, D)``.
:data:`PRIORS` and :func:`make_prior` pick one by name, as the filter and the
command line do.
"""

from __future__ import annotations

from .angular import AngularPrior
from .base import Prior
from .brownian import BrownianPrior
from .state.dynamics import DYNAMICS, ConstantVelocityPrior
from .learning import parse_scales
from .projected import ProjectedPrior
from .tangent import TangentPrior
from ..errors import ArgumentError

__all__ = ["Prior", "AngularPrior", "ProjectedPrior", "TangentPrior", "BrownianPrior", "PRIORS", "make_prior",
           "parse_scales", "ConstantVelocityPrior", "DYNAMICS"]

PRIORS = {"angular": AngularPrior, "projected": ProjectedPrior, "tangent": TangentPrior,
          "brownian": BrownianPrior}


def make_prior(name: str, skeleton=None, variances=None, *, motion=None, model=None, scales=None, **kwargs):
    """A prior by name: from explicit ``skeleton`` and ``variances``, or learned from ``motion``.

    Parameters
    ----------
    name : "angular", "projected", "tangent" or "brownian"
    skeleton, variances : the model and its variances ((D,) angular, (3L,) spatial)
    motion, model : learn the variances from this recording (on its tracking skeleton ``model``)
    scales : per-end-effector (spatial) or per-DoF/point (angular) standard-deviation factors
    kwargs : passed on (``solver=...`` for the projected prior, ``damping=...`` for the tangent one,
        ``steps=...`` for the Brownian one, ``fit=...`` a precomputed :class:`~artrack.manifold.fitting.FitResult` for the angular one)
    """
    if name not in PRIORS:
        raise ArgumentError(f"prior must be one of {sorted(PRIORS)}, got {name!r}")
    cls = PRIORS[name]
    if motion is not None:
        return cls.from_motion(motion, model, scales=scales, **kwargs)
    if skeleton is None or variances is None:
        raise ArgumentError("make_prior needs either motion=... or both skeleton and variances")
    prior = cls(skeleton, variances, **kwargs)
    return prior.with_scales(scales) if scales else prior
