"""A prior's own noise at a smaller scale: the diffusion step of the annealed particle filter's layers.

The annealed layers of :mod:`artrack.filter.annealed` move the particles
between two resamplings with the noise of the frame's prior, shrunk by a factor
``s`` (``s = c^m`` at layer m), and centred on the particle itself (no
prediction: the frame's drift, the velocity's step, was applied once by the
prior's own draw). :func:`diffuse` gives that move for every prior of this
package, through what each one already exposes:

* angular, projected, tangent and Brownian priors draw their noise as
  ``std * standard_normal`` (:class:`~.angular.AngularPrior`, ...): a shallow
  copy whose ``std`` is ``s · std`` draws ``p(θ | θ_prev)`` at scale s
  (truncated or projected as the prior is). ``s`` may be a scalar or an array
  that broadcasts against ``std`` ((K,) per variance, (N, K) per particle);
* :class:`~.dynamics.ConstantVelocityPrior`: the velocity takes a step of its
  own noise at scale s, ``v' = v + s · noise · ε``; the pose's DoFs C move by
  the same ``v' − v`` (a changed velocity changes where the particle is this
  frame, as in a full step), then the base prior's noise at scale s;
* :class:`~.limbscale.LimbScalePrior`: the particle's own per-limb factors
  times s (the factors themselves do not drift within a frame), and the
  velocity's noise times the particle's velocity factor and s;
* :class:`~.mixture.MixturePrior`: each particle diffused by its own
  component (the labels are kept);
* :class:`~.adaptive.AdaptivePrior`: its current (adapted) inner prior,
  without observing anything.

A prior of another kind may define ``diffuse(theta, state, scale, rng) ->
(theta, state)`` itself; :func:`diffuse` calls it first. Poses (N, D),
states (N, S) or None; every draw stays within the joint limits (as the
prior's own draw does).
"""

from __future__ import annotations

import copy

import numpy as np

from ..errors import ArgumentError
from .base import check_rng, check_theta_prev

__all__ = ["diffuse", "scaled"]


def scaled(prior, scale):
    """A shallow copy of a first-order prior with ``std`` × ``scale`` (the prior's draw at that scale)."""
    if not hasattr(prior, "std") or hasattr(prior, "sample_state"):
        raise ArgumentError(f"{type(prior).__name__} has no noise scale (a first-order prior with a std)")
    s = np.asarray(scale, dtype=np.float64)
    if not (np.all(np.isfinite(s)) and np.all(s > 0)):
        raise ArgumentError(f"the diffusion scale must be finite and > 0, got {scale!r}")
    b = copy.copy(prior)
    b.std = np.asarray(prior.std) * s
    return b


def _first_order(prior, theta, scale, rng):
    return np.asarray(scaled(prior, scale).sample(theta, rng), dtype=np.float64)


def _velocity(vm, theta, v, noise, scale, rng):
    """(centre (N, D), v') after a velocity step of ``noise`` (N or 1, |C|) × scale about ``v``."""
    v2 = v + scale * noise * rng.standard_normal(v.shape)
    th = np.array(theta, dtype=np.float64, copy=True)
    th[:, vm.dofs] += v2 - v
    return vm.skeleton.clip(th), v2


def diffuse(prior, theta, state, scale: float, rng: np.random.Generator):
    """``(theta (N, D), state)``: every particle moved by ``prior``'s noise at ``scale`` (see the module docstring).

    ``state`` is the prior's per-particle state (None for a first-order prior); it is returned updated
    (a velocity diffused with the pose), never shared with the input.
    """
    from .state.adaptive import AdaptivePrior
    from .state.dynamics import ConstantVelocityPrior
    from .state.limbscale import LimbScalePrior
    from .state.mixture import MixturePrior
    rng = check_rng(rng)
    s = float(scale)
    if not (np.isfinite(s) and s > 0):
        raise ArgumentError(f"the diffusion scale must be a finite number > 0, got {scale!r}")
    if hasattr(prior, "diffuse"):
        return prior.diffuse(theta, state, s, rng)
    th, _ = check_theta_prev(prior.skeleton, theta, "theta")
    if isinstance(prior, AdaptivePrior):
        return diffuse(prior.inner, th, state, s, rng)
    if isinstance(prior, ConstantVelocityPrior):
        st = np.asarray(state, dtype=np.float64)
        centre, v = _velocity(prior, th, st, prior.noise, s, rng)
        return _first_order(prior.base, centre, s, rng), v
    if isinstance(prior, LimbScalePrior):
        st = np.array(state, dtype=np.float64, copy=True)
        f = prior.factors(st)
        centre = th
        if prior.velocity is not None:
            nv = prior.n_velocity
            centre, st[:, :nv] = _velocity(prior.velocity, th, st[:, :nv], prior.velocity.noise * f[:, -1:], s,
                                           rng)
        return prior.draw(centre, s * f[:, :prior.n_groups], rng), st
    if isinstance(prior, MixturePrior):
        st = np.array(state, dtype=np.float64, copy=True)
        labels = prior.labels(st)
        out = np.empty_like(th)
        for k in np.unique(labels):
            idx = np.flatnonzero(labels == k)
            comp = prior.components[k]
            if prior.inner_dim:
                out[idx], st[idx, :-1] = diffuse(comp, th[idx], st[idx, :-1], s, rng)
            else:
                out[idx] = diffuse(comp, th[idx], None, s, rng)[0]
        return out, st
    if hasattr(prior, "sample_state"):
        raise ArgumentError(f"{type(prior).__name__} is a second-order prior without a diffuse() method: the "
                            f"annealed layers cannot move it")
    return _first_order(prior, th, s, rng), state
