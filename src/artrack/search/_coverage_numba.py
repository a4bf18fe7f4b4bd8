"""Compiled coverage and free-space charges of the search score's bone samples: one pass over the points.

The same numbers as :meth:`artrack.search.annealing.SearchScore.sample_charges_reference` (two KD-tree
queries and their numpy post-processing): for every bone sample ``s`` of radius ``r``

* the coverage charge ``min(max(d − r, 0), τ)² / (2σ²)``, ``d`` the distance to the nearest cloud point;
* with one camera at ``c``, the free-space charge: among the ``k`` rays of the cloud (unit vectors from
  ``c`` to the points) nearest the sample's own direction (by chord), those passing within ``r`` of the
  sample (lateral distance ``chord · |s − c|``) give the nearest ray end behind it, ``behind``; the charge
  is ``min(max(behind − r − 2σ, 0), τ)² / (2σ²)`` (0 when no ray passes that near).

Why brute force: the search scores a few hundred points (the start's ``search_points``) against some
thousands of samples a call; a KD-tree query pays a per-sample traversal and the numpy steps after it
allocate several (M, k) arrays, while per sample two branch-free loops over the points (squared distance,
squared chord) vectorise, and the ``k`` smallest chords are kept by insertion among the rays within
``r / |s − c|`` of the sample's direction only (a ray passing farther never counts, and every nearer ray
ranks before it, so the near rays among the ``k`` nearest are the same). Serial: the start runs its kernels on one thread. Shapes: samples (M, 3), radii (M,), points
(K, 3) metres; rays (K, 3) unit vectors and depths (K,) metres.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["sample_charges"]


#: a finite "infinity": the kernel is compiled with fast-math (its min-reductions vectorise), which assumes
#: no infinities; every distance it handles is far below this
_FAR = 1e300


@njit(cache=True, boundscheck=False, fastmath=True)
def _charges(S, r, P, rays, depth, c, half, k, tau, sigma):  # pragma: no cover - compiled
    M, K = S.shape[0], P.shape[0]
    out = np.empty(M)
    inv = 1.0 / (2.0 * sigma * sigma)
    best_c = np.empty(k)
    best_j = np.empty(k, np.int64)
    d2 = np.empty(K)
    c2 = np.empty(K)
    px, py, pz = P[:, 0].copy(), P[:, 1].copy(), P[:, 2].copy()
    qx, qy, qz = rays[:, 0].copy(), rays[:, 1].copy(), rays[:, 2].copy()
    for m in range(M):
        sx, sy, sz = S[m, 0], S[m, 1], S[m, 2]
        vx, vy, vz = sx - c[0], sy - c[1], sz - c[2]
        ds = np.sqrt(vx * vx + vy * vy + vz * vz)
        ux, uy, uz = vx / ds, vy / ds, vz / ds
        # branch-free passes (vectorised), then the selections
        for j in range(K):
            dx, dy, dz = px[j] - sx, py[j] - sy, pz[j] - sz
            d2[j] = dx * dx + dy * dy + dz * dz
        dmin = _FAR
        for j in range(K):
            dmin = min(dmin, d2[j])
        if half:
            for j in range(K):
                ex, ey, ez = qx[j] - ux, qy[j] - uy, qz[j] - uz
                c2[j] = ex * ex + ey * ey + ez * ez
            # only rays passing within r of the sample can count, and they rank before every other ray: the
            # k nearest of those are the near ones among the k nearest of all
            bound = (r[m] / ds) ** 2
            for q in range(k):
                best_c[q] = bound
                best_j[q] = -1
            for j in range(K):
                x = c2[j]
                if x <= best_c[k - 1]:
                    q = k - 1
                    while q > 0 and best_c[q - 1] > x:
                        best_c[q] = best_c[q - 1]
                        best_j[q] = best_j[q - 1]
                        q -= 1
                    best_c[q] = x
                    best_j[q] = j
        g = min(max(np.sqrt(dmin) - r[m], 0.0), tau)
        charge = g * g * inv
        if half:
            behind = _FAR
            for q in range(k):
                if best_j[q] >= 0 and np.sqrt(best_c[q]) * ds <= r[m]:
                    b = depth[best_j[q]] - ds
                    if b < behind:
                        behind = b
            if behind < _FAR:
                g = min(max(behind - r[m] - 2.0 * sigma, 0.0), tau)
                charge += g * g * inv
        out[m] = charge
    return out


def sample_charges(samples, radii, points, rays, depth, camera_centre, *, k: int, tau: float,
                   sigma: float) -> np.ndarray:
    """(M,) the coverage (+ free-space where ``camera_centre`` is not None) charge of every sample
    (module docstring); ``rays``/``depth`` the points' unit directions from the camera and distances (any
    (K, 3)/(K,) arrays when ``camera_centre`` is None)."""
    S = np.ascontiguousarray(samples, dtype=np.float64).reshape(-1, 3)
    r = np.ascontiguousarray(radii, dtype=np.float64).reshape(-1)
    P = np.ascontiguousarray(points, dtype=np.float64)
    half = camera_centre is not None
    c = np.zeros(3) if not half else np.ascontiguousarray(camera_centre, dtype=np.float64).reshape(3)
    R = np.ascontiguousarray(rays, dtype=np.float64).reshape(-1, 3)
    dep = np.ascontiguousarray(depth, dtype=np.float64).reshape(-1)
    return _charges(S, r, P, R, dep, c, half, int(k), float(tau), float(sigma))
