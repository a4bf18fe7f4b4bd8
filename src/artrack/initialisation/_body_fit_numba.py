"""Compiled point and coverage residuals of the bone-length fit (initialisation/body_fit.py), one frame a call.

The same numbers as :func:`artrack.initialisation.body_fit.skin_residuals_reference` (a (K, B) numpy array of
point-to-segment distances and a KD-tree query): for every cloud point ``z_k`` its signed distance to the
nearest bone's skin ``min_b (dist(z_k, a_b → e_b) − r_b)``, and for every bone sample ``s_m`` its distance to
the nearest cloud point. The fit evaluates them some hundreds of times on a few hundred points and some tens of
samples, where the numpy version's temporaries and the tree's per-query cost are most of the time. Serial (the
start runs its kernels on one thread). Shapes: points (K, 3), segment ends a, e (B, 3), radii (B,), samples
(M, 3), metres.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["skin_residuals"]


@njit(cache=True, boundscheck=False, fastmath=False)
def _residuals(P, a, e, r, S):  # pragma: no cover - compiled
    K, B, M = P.shape[0], a.shape[0], S.shape[0]
    ab = e - a
    inv = np.empty(B)
    for b in range(B):
        inv[b] = 1.0 / max(ab[b, 0] * ab[b, 0] + ab[b, 1] * ab[b, 1] + ab[b, 2] * ab[b, 2], 1e-12)
    point = np.empty(K)
    for k in range(K):
        best = np.inf
        for b in range(B):
            wx, wy, wz = P[k, 0] - a[b, 0], P[k, 1] - a[b, 1], P[k, 2] - a[b, 2]
            t = (wx * ab[b, 0] + wy * ab[b, 1] + wz * ab[b, 2]) * inv[b]
            t = min(max(t, 0.0), 1.0)
            dx, dy, dz = wx - t * ab[b, 0], wy - t * ab[b, 1], wz - t * ab[b, 2]
            d = np.sqrt(dx * dx + dy * dy + dz * dz) - r[b]
            if d < best:
                best = d
        point[k] = best
    nn = np.empty(M)
    for m in range(M):
        best = np.inf
        for k in range(K):
            dx, dy, dz = P[k, 0] - S[m, 0], P[k, 1] - S[m, 1], P[k, 2] - S[m, 2]
            d2 = dx * dx + dy * dy + dz * dz
            if d2 < best:
                best = d2
        nn[m] = np.sqrt(best)
    return point, nn


def skin_residuals(points, a, e, radii, samples):
    """``(point (K,), nn (M,))``: each point's distance to the nearest bone's skin and each sample's distance to
    the nearest point (module docstring)."""
    f = np.ascontiguousarray
    return _residuals(f(points, np.float64), f(a, np.float64), f(e, np.float64), f(radii, np.float64),
                      f(np.reshape(samples, (-1, 3)), np.float64))
