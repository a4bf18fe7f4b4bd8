"""Compiled per-group weights of :func:`artrack.search.limbs.grouped_anneal`: the bisection on log β, row by row.

The NumPy form (:func:`artrack.search.limbs._group_weights`) runs the 40 bisection steps over all rows at once,
each step a handful of small array calls; for the recovery's few rows of a few dozen particles those calls'
overhead is the whole cost. This kernel runs the same steps (same bracket, same order of operations) in one
loop per row; its weights equal the NumPy form's to rounding (``tests/search/test_limbs_numba.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, boundscheck=False)
def group_weights(ll, alpha):
    """(G, n) normalised weights exp(β ll) per row, β such that ESS ≈ ``alpha`` n (bisection on log β)."""
    G, n = ll.shape
    out = np.zeros((G, n))
    d = np.empty(n)
    w = np.empty(n)
    for g in range(G):
        top = -np.inf
        for i in range(n):
            if ll[g, i] > top:
                top = ll[g, i]
        for i in range(n):
            v = ll[g, i] - top
            d[i] = v if np.isfinite(v) else -np.inf
        lo, hi = -12.0, 6.0
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            b = np.exp(mid)
            s = 0.0
            for i in range(n):
                w[i] = np.exp(b * d[i])
                s += w[i]
            q = 0.0
            for i in range(n):
                w[i] /= s
                q += w[i] * w[i]
            if 1.0 / q > alpha * n:
                lo = mid
            else:
                hi = mid
        b = np.exp(lo)
        s = 0.0
        for i in range(n):
            w[i] = np.exp(b * d[i])
            s += w[i]
        for i in range(n):
            out[g, i] = w[i] / s
    return out


@njit(cache=True, boundscheck=False)
def resample_diffuse(X, W, u, z, noise_scale, floor, mask, lower, upper):
    """One layer's move of :func:`artrack.search.limbs.grouped_anneal`, every group at once: (G, n, D) poses.

    Per group ``g``: the weighted mean and spread of ``X[g]`` (D,) under ``W[g]``; systematic resampling of the
    particles at ``(u[g] + i) / n`` (the first index whose cumulative weight reaches it, the last weight's sum
    set to 1 as the NumPy form does); each survivor moved by ``z`` (G, n, D, standard normal draws) times
    ``max(noise_scale · spread, floor)`` on the DoFs of ``mask`` (G, D; 1 moves, 0 holds), and clipped into
    [lower, upper]. The NumPy form's numbers to rounding (its sums run in another order).
    """
    G, n, D = X.shape
    out = np.empty_like(X)
    mean = np.empty(D)
    sd = np.empty(D)
    c = np.empty(n)
    for g in range(G):
        for d in range(D):
            s = 0.0
            for i in range(n):
                s += W[g, i] * X[g, i, d]
            mean[d] = s
        for d in range(D):
            s = 0.0
            for i in range(n):
                e = X[g, i, d] - mean[d]
                s += W[g, i] * e * e
            sd[d] = max(noise_scale * np.sqrt(max(s, 0.0)), floor[d]) * mask[g, d]
        s = 0.0
        for i in range(n):
            s += W[g, i]
            c[i] = s
        c[n - 1] = 1.0
        j = 0
        for i in range(n):
            t = (u[g] + i) / n
            while j < n - 1 and c[j] < t:  # the targets rise, so the search goes on from the last index
                j += 1
            for d in range(D):
                out[g, i, d] = min(max(X[g, j, d] + z[g, i, d] * sd[d], lower[d]), upper[d])
    return out


@njit(cache=True, boundscheck=False)
def ess_beta(ll, alpha, max_beta):
    """β of :func:`artrack.search.annealing.beta_for_ess` for ``ll`` (N,): the same bracket, cap and 40 halvings
    of log β (``max_beta`` <= 0: no cap), the ESS as (Σw)² / Σw² in one loop (the NumPy form normalises the
    weights first: equal to rounding)."""
    n = ll.shape[0]
    top = -np.inf
    for i in range(n):
        if ll[i] > top:
            top = ll[i]
    d = np.empty(n)
    for i in range(n):
        d[i] = ll[i] - top
    lo, hi = -12.0, 6.0
    if max_beta > 0.0:
        if _ess(d, max_beta) >= alpha * n:
            return max_beta
        hi = min(hi, np.log(max_beta))
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if _ess(d, np.exp(mid)) > alpha * n:
            lo = mid
        else:
            hi = mid
    return np.exp(lo)


@njit(cache=True, boundscheck=False, inline="always")
def _ess(d, b):
    """The effective sample size (Σw)² / Σw² of the weights exp(b d) (N,)."""
    s = 0.0
    q = 0.0
    for i in range(d.shape[0]):
        w = np.exp(b * d[i])
        s += w
        q += w * w
    return s * s / q
