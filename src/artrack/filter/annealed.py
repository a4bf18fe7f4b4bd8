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
        θ^i   ← diffuse(θ^i; the prior's noise × c^m)             (:func:`artrack.priors.diffusion.diffuse`)
    final layer: log w^i = log p(Z_t | θ^i), the full likelihood, weighed by the filter as usual

β_m is found by bisection (:func:`artrack.search.annealing.beta_for_ess`, the
start search's rule), capped at 1: where the full likelihood already keeps
α N particles it is used as it is. The diffusion shrinks geometrically with the
layer (``shrink`` = c < 1), so that the search first explores around the
survivors and then refines. The final weights are the full likelihood's, so
the filter's estimate stays its weighted mean and its ESS is reported as
without layers. A velocity (the second-order priors' state) is resampled with
its particle in every layer and diffused with its own noise (see
:mod:`artrack.priors.diffusion`).

Cost. ``K`` layers cost K likelihood evaluations and K − 1 extra draws of
the prior's noise a frame (about K × the time of one layer): compare K layers
of N/K particles with one layer of N.

Partitioned layers (MacCormick & Isard, ECCV 2000; Deutscher & Reid, IJCV 2005). With ``partitions``
(a list of DoF index arrays), layer m diffuses only the DoFs of partition (m − 1) mod P, the others keep
the pose (and the velocity) the survivors had: each layer searches a few DoFs at a time, so that a good
limb is not thrown away because another one drew badly. The diffusion's scale shrinks by ``shrink`` once
every partition has had its layer (with two partitions and K = 3: both at 0.5). :func:`body_partitions` gives two: the root's
and the legs' DoFs first (a walker's swing leg, where the search is needed most), then the rest.

Layers on a share of the points. With ``max_points`` (:class:`AnnealSettings`), the intermediate layers
weigh at most that many of the frame's points, evenly spread, their sum scaled back to the whole cloud's
(:class:`artrack.observation.subsample.SubsampledLikelihood`): a layer only selects the survivors, by a
β chosen for their spread; the final layer, whose weights the filter keeps, weighs every point.

Degenerate layers. A frame without points, or a layer whose likelihood is −inf
or NaN for every particle, is not annealed (nothing to select by); a NaN for
some particles gives them weight 0.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..errors import ArgumentError
from ..priors.diffusion import diffuse
from .resampling import resample

__all__ = ["AnnealSettings", "anneal_layers", "body_partitions", "ALPHA", "SHRINK"]

#: share of the particles each intermediate layer keeps (its ESS / N): Deutscher et al.'s survival rate
#: α = 0.5, the start search's (:func:`artrack.search.annealing.anneal`) too
ALPHA = 0.5
#: the diffusion's std factor per layer: layer m moves the survivors by the prior's noise × SHRINK^m
SHRINK = 0.5


@dataclass(frozen=True)
class AnnealSettings:
    """``layers`` K ≥ 1 (1: no annealing), ``alpha`` in (0, 1), ``shrink`` c in (0, 1], ``max_points``: the
    most points an intermediate layer weighs (None: every point)."""

    layers: int = 1
    alpha: float = ALPHA
    shrink: float = SHRINK
    max_points: int | None = None

    def __post_init__(self):
        if isinstance(self.layers, bool) or int(self.layers) != self.layers or self.layers < 1:
            raise ArgumentError(f"layers must be a positive integer, got {self.layers!r}")
        if not (0.0 < float(self.alpha) < 1.0):
            raise ArgumentError(f"the annealing's alpha (surviving share) must lie in (0, 1), got {self.alpha!r}")
        if not (0.0 < float(self.shrink) <= 1.0):
            raise ArgumentError(f"the annealing's shrink factor must lie in (0, 1], got {self.shrink!r}")
        points = self.max_points
        if points is not None and (isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 1):
            raise ArgumentError(f"the layers' max_points must be a number of points >= 1, got {self.max_points!r}")


def body_partitions(model) -> list:
    """``[root and legs DoFs, every other DoF]`` (index arrays) of a tracking skeleton."""
    from ..priors.state.dynamics import velocity_scope_dofs

    first = velocity_scope_dofs(model, "legs")
    rest = np.setdiff1d(np.arange(model.n_dof), first)
    return [first, rest] if rest.size else [first]


def _keep_outside(prior, part, before, after, state_before, state_after):
    """``after`` with the DoFs outside ``part`` (and the state columns that move with them: the prior's
    ``state_dofs``) as in ``before``."""
    out = np.array(after, dtype=np.float64, copy=True)
    outside = np.setdiff1d(np.arange(out.shape[1]), part)
    out[:, outside] = before[:, outside]
    if state_after is None:
        return out, None
    st = np.array(state_after, dtype=np.float64, copy=True)
    dofs = getattr(prior, "state_dofs", None)
    if dofs is not None:
        dofs = np.asarray(dofs)
        cols = np.flatnonzero((dofs >= 0) & ~np.isin(dofs, part))
        st[:, cols] = np.asarray(state_before)[:, cols]
    return out, st


def _beta(ll, alpha) -> float:
    """β of :func:`~artrack.search.annealing.beta_for_ess` (capped at 1) by its compiled form
    (:func:`artrack.search._limbs_numba.ess_beta`: one loop instead of some hundred small array calls; equal to
    rounding)."""
    from ..search._limbs_numba import ess_beta

    return float(ess_beta(np.ascontiguousarray(ll, dtype=np.float64), float(alpha), 1.0))


def _log_likelihood(likelihood, particles, points) -> np.ndarray:
    ll = np.asarray(likelihood.log_likelihood(particles, points), dtype=np.float64)
    if np.any(ll == np.inf):
        raise ArgumentError("the likelihood returned +inf for some particle")
    return np.where(np.isnan(ll), -np.inf, ll)


def anneal_layers(prior, likelihood, particles, state, log_weights, points, rng: np.random.Generator,
                  settings: AnnealSettings, scheme: str = "systematic", partitions=None, timings=None):
    """The intermediate layers 1 … K−1 of one frame (see the module docstring).

    Parameters
    ----------
    prior : the filter's prior (its noise is diffused at each layer's scale)
    likelihood : ``log_likelihood(theta (N, D), points (K, 3)) -> (N,)``
    particles : (N, D) the prior's prediction for this frame
    state : (N, S) per-particle state or None
    log_weights : (N,) the filter's normalised log-weights before this frame's evidence
    points : (K, 3) metres, K ≥ 1
    partitions : None (every layer diffuses every DoF) or a list of DoF index arrays (partitioned layers)
    timings : None, or a dict that receives each layer's seconds: ``layer_m`` (all of it) and ``layer_m_weigh``
        (its likelihood)

    Returns ``(particles, state, log_weights, betas)``: the particles of the final layer, their state,
    their log-weights before the final layer's likelihood (uniform after an intermediate resampling), and
    the β of every intermediate layer that was annealed (a list, at most K − 1).
    """
    n = len(particles)
    betas = []
    if settings.layers <= 1 or n <= 1 or len(points) == 0:
        return particles, state, log_weights, betas
    if settings.max_points is not None:
        from ..observation.subsample import SubsampledLikelihood

        likelihood = SubsampledLikelihood(likelihood, settings.max_points)
    for m in range(1, settings.layers):
        t0 = time.perf_counter()
        ll = _log_likelihood(likelihood, particles, points)
        t1 = time.perf_counter()
        total = np.asarray(log_weights, dtype=np.float64)
        usable = np.isfinite(ll) & np.isfinite(total)
        if not usable.any():
            break  # nothing to select by: the final layer's weights (reset by the filter) decide
        # β from the likelihood's spread over the particles that still have weight; the previous
        # frame's weights (when it did not resample) multiply in, so the ESS is α N exactly when they
        # are uniform (the default: resampling every frame)
        beta = _beta(np.where(usable, ll, -np.inf), settings.alpha)
        lw = total + beta * ll
        w = np.exp(lw - lw.max())
        w /= w.sum()
        idx = resample(w, rng, scheme)
        particles = particles[idx]
        if state is not None:
            state = state[idx]
        # partitioned: each partition in turn, the scale shrinking once every partition has had its turn
        rounds = m if not partitions else (m - 1) // len(partitions) + 1
        moved, moved_state = diffuse(prior, particles, state, settings.shrink ** rounds, rng)
        if partitions:
            moved, moved_state = _keep_outside(prior, np.asarray(partitions[(m - 1) % len(partitions)]),
                                               particles, moved, state, moved_state)
        particles, state = np.asarray(moved, dtype=np.float64), moved_state
        log_weights = np.full(n, -np.log(n))
        betas.append(beta)
        if timings is not None:
            timings[f"layer_{m}_weigh"] = t1 - t0
            timings[f"layer_{m}"] = time.perf_counter() - t0
    return particles, state, log_weights, betas
