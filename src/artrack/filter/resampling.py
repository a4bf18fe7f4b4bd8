"""Resampling schemes for the particle filter, and log-space weight helpers.

Every scheme maps normalised weights ``w`` (N,) to N ancestor indices whose
expected counts are ``N w``. They differ in variance: multinomial draws N
independent indices; stratified draws one uniform in each of N equal strata;
systematic uses a single uniform shifted by 1/N (lowest variance in practice,
the default); residual keeps ``floor(N w)`` copies and draws the rest
multinomially. (As in Chopin's ``particles`` library, with an explicit
``numpy.random.Generator``.)
"""

from __future__ import annotations

import numpy as np
from ..errors import ArgumentError

__all__ = ["SCHEMES", "resample", "systematic", "stratified", "residual", "multinomial",
           "log_normalise", "effective_sample_size"]


def _inverse_cdf(uniforms: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Indices i with cumsum(w)[i-1] <= u < cumsum(w)[i], for sorted ``uniforms`` in [0, 1)."""
    cdf = np.cumsum(weights)
    cdf[-1] = 1.0  # guard against round-off leaving the last bin short
    return np.minimum(np.searchsorted(cdf, uniforms, side="right"), len(weights) - 1)


def multinomial(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    N = len(weights)
    return _inverse_cdf(np.sort(rng.random(N)), weights)


def stratified(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    N = len(weights)
    return _inverse_cdf((np.arange(N) + rng.random(N)) / N, weights)


def systematic(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    N = len(weights)
    return _inverse_cdf((np.arange(N) + rng.random()) / N, weights)


def residual(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    N = len(weights)
    scaled = N * weights
    counts = np.floor(scaled).astype(np.int64)
    kept = np.repeat(np.arange(N), counts)
    rest = N - kept.size
    if rest == 0:
        return kept
    remainder = scaled - counts
    remainder /= remainder.sum()
    return np.concatenate([kept, _inverse_cdf(np.sort(rng.random(rest)), remainder)])


SCHEMES = {"systematic": systematic, "stratified": stratified, "residual": residual,
           "multinomial": multinomial}


def resample(weights: np.ndarray, rng: np.random.Generator, scheme: str = "systematic") -> np.ndarray:
    """Ancestor indices (N,) drawn by ``scheme`` from normalised ``weights`` (N,)."""
    try:
        fn = SCHEMES[scheme]
    except KeyError:
        raise ArgumentError(f"unknown resampling scheme {scheme!r}; choose from {', '.join(SCHEMES)}") from None
    w = np.asarray(weights, dtype=float)
    if w.ndim != 1 or w.size == 0:
        raise ArgumentError(f"weights must be a non-empty 1-D array, got shape {w.shape}")
    if np.any(~np.isfinite(w)) or np.any(w < 0) or not np.isclose(w.sum(), 1.0, atol=1e-8):
        raise ArgumentError("weights must be finite, non-negative and sum to 1")
    return fn(w, rng)


def log_normalise(log_weights: np.ndarray) -> tuple[np.ndarray, float]:
    """Normalised weights and log of their sum, by log-sum-exp.

    Returns ``(w, log_sum)``; ``w`` sums to 1. Raises ``FloatingPointError``
    when no weight is finite (the caller decides how to recover).
    """
    lw = np.asarray(log_weights, dtype=float)
    finite = np.isfinite(lw)
    if not finite.any() or np.any(np.isnan(lw)) or np.any(lw == np.inf):
        raise FloatingPointError("no usable log-weight (all -inf, NaN or +inf)")
    m = lw.max()
    w = np.exp(lw - m)
    s = w.sum()
    return w / s, float(m + np.log(s))


def effective_sample_size(weights: np.ndarray) -> float:
    """ESS = 1 / Σ w², from normalised weights; between 1 and N."""
    w = np.asarray(weights, dtype=float)
    return float(1.0 / np.sum(w * w))
