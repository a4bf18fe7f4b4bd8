"""A likelihood weighed on an evenly spread share of the points, scaled back to the whole cloud's sum.

The likelihood is a sum over the points (:mod:`artrack.observation.likelihood`), and its cost grows with
them; a search that only has to rank poses near each other (an annealed layer's selection, the recovery's
refits) can rank them on every ``K / k``-th point. :class:`SubsampledLikelihood` keeps ``k`` of the ``K``
points, evenly spaced in the cloud's order (deterministic: no random draw, so a run's random stream is
unchanged), and multiplies their sum by ``K / k``, so that its values estimate the whole cloud's: margins
in nats and a static pose prior in the weights (:class:`artrack.priors.trunk.TrunkWeighted`, whose term
does not grow with the points and is therefore added unscaled) keep their meaning.

What it changes: the ranking of poses whose difference lies in a few points (a hand's tip) is noisier; the
filter's final weights and the recovery's final comparison stay on every point.
"""

from __future__ import annotations

import numpy as np

from ..errors import ArgumentError

__all__ = ["SubsampledLikelihood", "spread_indices", "subsample_points", "reference_log_likelihood"]


def spread_indices(n: int, k: int) -> np.ndarray:
    """``min(k, n)`` indices into ``n`` items, evenly spaced and increasing (all of them when ``k >= n``)."""
    if k >= n:
        return np.arange(n)
    return (np.arange(k, dtype=np.int64) * n) // k


def subsample_points(points, max_points: int):
    """``(points (k, 3), scale)``: at most ``max_points`` of ``points`` (K, 3), evenly spread, and K / k."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) <= max_points:
        return pts, 1.0
    idx = spread_indices(len(pts), max_points)
    return pts[idx], len(pts) / len(idx)


class SubsampledLikelihood:
    """``likelihood`` (``log_likelihood(theta (N, D), points (K, 3)) -> (N,)``) on at most ``max_points``
    of each cloud, its sum over them scaled by K / k (see the module docstring).

    A ``likelihood`` with a ``data`` attribute (a likelihood with a static pose prior in it) is taken as
    data + prior: the prior's term (the likelihood of no points) is added once, unscaled.
    """

    def __init__(self, likelihood, max_points: int):
        if isinstance(max_points, bool) or not isinstance(max_points, (int, np.integer)) or max_points < 1:
            raise ArgumentError(f"max_points must be a number of points >= 1, got {max_points!r}")
        self.likelihood = likelihood
        self.max_points = int(max_points)
        self.data = getattr(likelihood, "data", None)

    def __repr__(self):
        return f"SubsampledLikelihood({self.likelihood!r}, max_points={self.max_points})"

    def log_likelihood(self, theta, points) -> np.ndarray:
        pts, scale = subsample_points(points, self.max_points)
        if scale == 1.0:
            return np.asarray(self.likelihood.log_likelihood(theta, pts), dtype=np.float64)
        if self.data is None:
            return scale * np.asarray(self.likelihood.log_likelihood(theta, pts), dtype=np.float64)
        prior = np.asarray(self.likelihood.log_likelihood(theta, pts[:0]), dtype=np.float64)
        return scale * np.asarray(self.data.log_likelihood(theta, pts), dtype=np.float64) + prior

    __call__ = log_likelihood


def reference_log_likelihood(likelihood, theta, points, max_points: int) -> np.ndarray:
    """The plain form of :meth:`SubsampledLikelihood.log_likelihood` for tests: a loop over the kept points,
    each point's log-likelihood (the likelihood of that point alone, less the prior's term) added up and
    scaled."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    K = len(pts)
    keep = [i for i in range(K) if max_points >= K or i in set(spread_indices(K, max_points).tolist())]
    scale = K / len(keep) if keep else 1.0
    data = getattr(likelihood, "data", None)
    prior = np.asarray(likelihood.log_likelihood(theta, pts[:0]), dtype=np.float64) if data is not None else 0.0
    total = np.zeros(len(np.atleast_2d(theta)))
    for i in keep:
        total = total + np.asarray(likelihood.log_likelihood(theta, pts[i:i + 1]), dtype=np.float64) - prior
    return scale * total + prior
