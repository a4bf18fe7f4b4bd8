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

__all__ = ["skin_residuals", "tree_positions", "frame_residuals"]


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


# --------------------------------------------------------------------------- tree walk and batched frames
@njit(cache=True, boundscheck=False, fastmath={"contract"})
def _tree_positions(R, root, off, parents, r_of, o_of):  # pragma: no cover - compiled
    N, J = r_of.shape[0], parents.shape[0]
    q = np.empty((N, J, 3))
    for n in range(N):
        i, o = r_of[n], o_of[n]
        for c in range(3):
            q[n, 0, c] = root[i, c]
        for j in range(1, J):
            a = parents[j]
            for c in range(3):
                # the rotation times the offset as numpy's matmul sums it (fused multiply-adds where the
                # machine has them), then the parent's position added
                t = R[i, a, c, 0] * off[o, j, 0] + R[i, a, c, 1] * off[o, j, 1] + R[i, a, c, 2] * off[o, j, 2]
                q[n, j, c] = q[n, a, c] + t
    return q


def tree_positions(R, root, offsets, parents, rotation_of=None, offsets_of=None):
    """(N, J, 3) joint positions: every joint its parent's position plus the parent's world rotation applied to
    its offset, the root at ``root``.

    ``R`` (M, J, 3, 3) world rotations and ``root`` (M, 3) of M poses; ``offsets`` (O, J, 3) (or (J, 3)) offset
    sets; result n walks pose ``rotation_of[n]`` with offset set ``offsets_of[n]`` (defaults: every pose with
    offset set 0). The compiled form of :meth:`artrack.initialisation.body_fit._Tree.positions` (its plain
    reference), equal to it to rounding: the rotation-offset product sums in the order numpy's matmul does.
    """
    f = np.ascontiguousarray
    off = np.asarray(offsets, np.float64)
    off = off[None] if off.ndim == 2 else off
    M = len(R)
    r_of = np.arange(M) if rotation_of is None else np.asarray(rotation_of, np.int64)
    o_of = np.zeros(len(r_of), np.int64) if offsets_of is None else np.asarray(offsets_of, np.int64)
    return _tree_positions(f(R, np.float64), f(root, np.float64), f(off), f(parents, np.int64), f(r_of, np.int64),
                           f(o_of, np.int64))


@njit(cache=True, boundscheck=False, fastmath=False)
def _frames(P, starts, frame, q, r, bones, ts, cov_w, sigma, row0, out):  # pragma: no cover - compiled
    B, S = bones.shape[0], ts.shape[0]
    a = np.empty((B, 3))
    e = np.empty((B, 3))
    X = np.empty((B * S, 3))
    for n in range(frame.shape[0]):
        f = frame[n]
        pts = P[starts[f]:starts[f + 1]]
        K = pts.shape[0]
        for b in range(B):
            for c in range(3):
                a[b, c] = q[n, bones[b, 0], c]
                e[b, c] = q[n, bones[b, 1], c]
            for s in range(S):
                for c in range(3):
                    X[b * S + s, c] = a[b, c] + ts[s] * (e[b, c] - a[b, c])
        point, nn = _residuals(pts, a, e, r[n], X)
        o = row0[n]
        for k in range(K):
            out[o + k] = point[k] / sigma
        o += K
        for b in range(B):
            for s in range(S):
                out[o + b * S + s] = cov_w[f] * max(nn[b * S + s] - r[n, b], 0.0) / sigma
    return out


def frame_residuals(points, starts, frame, q, radii, bones, ts, cov_w, sigma, row0, out):
    """The point and coverage residuals of N frame evaluations, written into ``out`` (flat) from ``row0[n]``.

    Evaluation n scores frame ``frame[n]``'s points ``points[starts[f]:starts[f + 1]]`` (all frames' clouds
    stacked, (ΣK, 3)) against joint positions ``q[n]`` (J, 3) and skin radii ``radii[n]`` (B,): K residuals
    ``min_b (d − r_b) / σ`` (:func:`skin_residuals`), then B·S coverage residuals
    ``cov_w[f] · max(nn − r_b, 0) / σ`` for ``S = len(ts)`` samples ``a + t (e − a)`` on every bone
    ``bones[b]`` = (a, e) joints — the numbers (and the order of operations) of the bone fit's residuals.
    """
    f = np.ascontiguousarray
    return _frames(f(points, np.float64), f(starts, np.int64), f(frame, np.int64), f(q, np.float64),
                   f(radii, np.float64), f(bones, np.int64), f(ts, np.float64), f(cov_w, np.float64), float(sigma),
                   f(row0, np.int64), out)
