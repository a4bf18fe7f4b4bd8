"""Compiled overlap depths and charges of :class:`artrack.search.overlap.Overlap`, pose by pose.

The NumPy form (:meth:`artrack.search.overlap.Overlap.depth_reference`) builds (N, P, S, 3) temporaries of the
mover samples, their offsets from the other segment and the nearest points on it; the start's search calls it
hundreds of times on tens to a few hundred poses, where those temporaries and the calls' overhead are the cost.
These kernels compute the same quantities in one serial loop (the start runs its kernels on one thread): for
every pose n, pair i (mover bone ``mv[i]``, other bone ``ot[i]``) and sample s at ``t[s]`` along the mover's
axis, the depth ``r[i] − d`` with ``d`` the sample's distance to the other's axis segment. Equal to the NumPy
form to rounding: its ``einsum`` dot products and ``norm`` may sum in another order. Shapes: positions
(N, J, 3) metres, bones (B, 2) joint indices, radii sums r (P,), depths (N, P, S), charges (N,).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["overlap_depth", "overlap_charge"]


@njit(cache=True, boundscheck=False, inline="always")
def _depth(pos, n, bones, mv, ot, r, t, i, s):  # pragma: no cover - compiled
    a0, e0 = bones[mv[i], 0], bones[mv[i], 1]
    A0, E0 = bones[ot[i], 0], bones[ot[i], 1]
    ux = pos[n, E0, 0] - pos[n, A0, 0]
    uy = pos[n, E0, 1] - pos[n, A0, 1]
    uz = pos[n, E0, 2] - pos[n, A0, 2]
    uu = max(ux * ux + uy * uy + uz * uz, 1e-12)
    ts = t[s]
    wx = pos[n, a0, 0] + ts * (pos[n, e0, 0] - pos[n, a0, 0]) - pos[n, A0, 0]
    wy = pos[n, a0, 1] + ts * (pos[n, e0, 1] - pos[n, a0, 1]) - pos[n, A0, 1]
    wz = pos[n, a0, 2] + ts * (pos[n, e0, 2] - pos[n, a0, 2]) - pos[n, A0, 2]
    c = min(max((wx * ux + wy * uy + wz * uz) / uu, 0.0), 1.0)
    dx, dy, dz = wx - c * ux, wy - c * uy, wz - c * uz
    return r[i] - np.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, boundscheck=False)
def overlap_depth(pos, bones, mv, ot, r, t):  # pragma: no cover - compiled
    """(N, P, S) the overlap depth (m) at every pose, pair and mover sample (< 0: apart)."""
    N, P, S = pos.shape[0], mv.shape[0], t.shape[0]
    out = np.empty((N, P, S))
    for n in range(N):
        for i in range(P):
            for s in range(S):
                out[n, i, s] = _depth(pos, n, bones, mv, ot, r, t, i, s)
    return out


@njit(cache=True, boundscheck=False)
def overlap_charge(pos, bones, mv, ot, r, t, rest, tau, sigma):  # pragma: no cover - compiled
    """(N,) Σ over pairs and samples of ``min(max(depth − rest, 0), τ)² / (2σ²)``, ``rest`` (P, S)."""
    N, P, S = pos.shape[0], mv.shape[0], t.shape[0]
    out = np.empty(N)
    den = 2 * sigma ** 2
    for n in range(N):
        acc = 0.0
        for i in range(P):
            for s in range(S):
                p = min(max(_depth(pos, n, bones, mv, ot, r, t, i, s) - rest[i, s], 0.0), tau)
                acc += p * p
        out[n] = acc / den
    return out
