"""A prior's own noise at a smaller scale: the diffusion step of the annealed particle filter's layers.

The annealed layers of :mod:`artrack.filter.annealed` move the particles
between two resamplings with the noise of the frame's prior, shrunk by a factor
``s`` (``s = c^m`` at layer m), and centred on the particle itself (no
prediction: the frame's drift, the velocity's step, was applied once by the
prior's own draw). Every prior says how it does that through its
``diffuse(theta, state, scale, rng) -> (theta, state)`` method (the protocol
of :mod:`.base`): the paper's priors draw ``std · s · ε``
(:class:`~.base.FirstOrderPrior`), the per-particle-state priors of
:mod:`.state` move their velocities and factors with the pose. :func:`diffuse`
checks the scale and asks the prior; a first-order prior of another package
that only has a ``std`` and ``sample`` is diffused as the paper's are.
Poses (N, D), states (N, S) or None; every draw stays within the joint limits.
"""

from __future__ import annotations

import numpy as np

from ..errors import ArgumentError
from .base import check_rng, check_theta_prev, scaled

__all__ = ["diffuse", "scaled"]


def diffuse(prior, theta, state, scale: float, rng: np.random.Generator):
    """``(theta (N, D), state)``: every particle moved by ``prior``'s noise at ``scale`` (see the module docstring).

    ``state`` is the prior's per-particle state (None for a first-order prior); it is returned updated
    (a velocity diffused with the pose), never shared with the input.
    """
    rng = check_rng(rng)
    s = float(scale)
    if not (np.isfinite(s) and s > 0):
        raise ArgumentError(f"the diffusion scale must be a finite number > 0, got {scale!r}")
    if hasattr(prior, "diffuse"):
        return prior.diffuse(theta, state, s, rng)
    if getattr(prior, "state_dim", 0) or hasattr(prior, "sample_state"):
        raise ArgumentError(f"{type(prior).__name__} is a second-order prior without a diffuse() method: the "
                            f"annealed layers cannot move it")
    th, _ = check_theta_prev(prior.skeleton, theta, "theta")
    return np.asarray(scaled(prior, s).sample(th, rng), dtype=np.float64), state
