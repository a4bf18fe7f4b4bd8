"""Annealed layers within a frame: a search that keeps up with motion faster than the prior's spread.

At 30 Hz a walker's swing ankle moves 10–15 cm a frame, several times the
spread a pooled prior gives it, and with one proposal a frame the filter keeps
the particles that moved least wrong: within a few frames the legs swap
(issue 11). The annealed particle filter (Deutscher, Blake & Reid, CVPR 2000)
searches within the frame instead. With ``K`` layers, after the prior's
prediction θ^i ~ p(θ_t | θ_{t-1}^i) (N, D):

    for m = 1 … K−1:
        ℓ^i   = log p(Z_t | θ^i)                                 (one likelihood evaluation of N particles)
        w^i   ∝ w_prev^i · exp(β_m ℓ^i),  β_m ≤ 1 such that ESS(w) = α N    (a softened likelihood)
        θ^i   ← θ^{a_i}, state^i ← state^{a_i}                    (resample: the state travels with the pose)
        θ^i   ← diffuse(θ^i; the prior's noise × c^m)             (:func:`artrack.models.priors.diffusion.diffuse`)
    final layer: log w^i = log p(Z_t | θ^i), the full likelihood, weighed by the filter as usual

β_m is found by bisection (:func:`artrack.models.annealing.beta_for_ess`, the
start search's rule), capped at 1: where the full likelihood already keeps
α N particles it is used as it is. The diffusion shrinks geometrically with the
layer (``shrink`` = c < 1), so that the search first explores around the
survivors and then refines. The final weights are the full likelihood's, so
the filter's estimate stays its weighted mean and its ESS is reported as
without layers. A velocity (the second-order priors' state) is resampled with
its particle in every layer and diffused with its own noise (see
:mod:`artrack.models.priors.diffusion`).

Cost. ``K`` layers cost K likelihood evaluations and K − 1 extra draws of
the prior's noise a frame (about K × the time of one layer): compare K layers
of N/K particles with one layer of N.

Degenerate layers. A frame without points, or a layer whose likelihood is −inf
or NaN for every particle, is not annealed (nothing to select by); a NaN for
some particles gives them weight 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ArgumentError
from ..models.annealing import beta_for_ess
from ..models.priors.diffusion import diffuse
from .resampling import resample

__all__ = ["AnnealSettings", "anneal_layers", "ALPHA", "SHRINK"]

#: share of the particles each intermediate layer keeps (its ESS / N): Deutscher et al.'s survival rate
#: α = 0.5, the start search's (:func:`artrack.models.annealing.anneal`) too
ALPHA = 0.5
#: the diffusion's std factor per layer: layer m moves the survivors by the prior's noise × SHRINK^m
SHRINK = 0.5


@dataclass(frozen=True)
class AnnealSettings:
    """``layers`` K ≥ 1 (1: no annealing), ``alpha`` in (0, 1), ``shrink`` c in (0, 1]."""

    layers: int = 1
    alpha: float = ALPHA
    shrink: float = SHRINK

    def __post_init__(self):
        if isinstance(self.layers, bool) or int(self.layers) != self.layers or self.layers < 1:
            raise ArgumentError(f"layers must be a positive integer, got {self.layers!r}")
        if not (0.0 < float(self.alpha) < 1.0):
            raise ArgumentError(f"the annealing's alpha (surviving share) must lie in (0, 1), got {self.alpha!r}")
        if not (0.0 < float(self.shrink) <= 1.0):
            raise ArgumentError(f"the annealing's shrink factor must lie in (0, 1], got {self.shrink!r}")


def _log_likelihood(likelihood, particles, points) -> np.ndarray:
    ll = np.asarray(likelihood.log_likelihood(particles, points), dtype=np.float64)
    if np.any(ll == np.inf):
        raise ArgumentError("the likelihood returned +inf for some particle")
    return np.where(np.isnan(ll), -np.inf, ll)


def anneal_layers(prior, likelihood, particles, state, log_weights, points, rng: np.random.Generator,
                  settings: AnnealSettings, scheme: str = "systematic"):
    """The intermediate layers 1 … K−1 of one frame (see the module docstring).

    Parameters
    ----------
    prior : the filter's prior (its noise is diffused at each layer's scale)
    likelihood : ``log_likelihood(theta (N, D), points (K, 3)) -> (N,)``
    particles : (N, D) the prior's prediction for this frame
    state : (N, S) per-particle state or None
    log_weights : (N,) the filter's normalised log-weights before this frame's evidence
    points : (K, 3) metres, K ≥ 1

    Returns ``(particles, state, log_weights, betas)``: the particles of the final layer, their state,
    their log-weights before the final layer's likelihood (uniform after an intermediate resampling), and
    the β of every intermediate layer that was annealed (a list, at most K − 1).
    """
    n = len(particles)
    betas = []
    if settings.layers <= 1 or n <= 1 or len(points) == 0:
        return particles, state, log_weights, betas
    for m in range(1, settings.layers):
        ll = _log_likelihood(likelihood, particles, points)
        total = np.asarray(log_weights, dtype=np.float64)
        usable = np.isfinite(ll) & np.isfinite(total)
        if not usable.any():
            break  # nothing to select by: the final layer's weights (reset by the filter) decide
        # β from the likelihood's spread over the particles that still have weight; the previous
        # frame's weights (when it did not resample) multiply in, so the ESS is α N exactly when they
        # are uniform (the default: resampling every frame)
        beta, _ = beta_for_ess(np.where(usable, ll, -np.inf), settings.alpha, max_beta=1.0)
        lw = total + beta * ll
        w = np.exp(lw - lw.max())
        w /= w.sum()
        idx = resample(w, rng, scheme)
        particles = particles[idx]
        if state is not None:
            state = state[idx]
        particles, state = diffuse(prior, particles, state, settings.shrink ** m, rng)
        particles = np.asarray(particles, dtype=np.float64)
        log_weights = np.full(n, -np.log(n))
        betas.append(beta)
    return particles, state, log_weights, betas
