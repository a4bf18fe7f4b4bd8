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
