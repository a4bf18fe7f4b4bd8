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
ranks before it, so the near rays among the ``k`` nearest are the same).

Only a slab of the points can matter to a sample, so :func:`_charges` visits only that slab. The coverage
charge saturates at ``τ`` once ``d ≥ r + τ``, and a point farther than ``r + τ`` along any one axis is farther
than that in space; so the points are sorted along the axis of their largest extent, and a sample visits
the contiguous run within ``r + τ`` (and a micrometre, for rounding) of it on that axis: the nearest point, if it
counts, is among them, and if none is, the charge is ``τ``'s either way. Likewise a ray passing within ``r`` of
a sample has a chord below ``r / |s − c|`` to the sample's direction, so it differs by less than that in every
component: the rays are sorted along their component of largest spread, and the near ones are taken from that
run (in the run's order, not the cloud's: the two passes can differ only where two rays of different depths have
bit-equal chords to a sample). For a person the slabs hold a fraction of the cloud; :func:`_charges_brute` (every point, every sample) is kept as the plain form and the tests
compare the two. A large call (:data:`~artrack.observation.threads.SMALL_WORK` sample–point pairs or more)
shares its samples out to the threads a filter step would use
(:func:`~artrack.observation.threads.step_threads`), a small one runs on one thread. Shapes: samples (M, 3), radii (M,), points (K, 3) metres; rays (K, 3) unit vectors and depths
(K,) metres.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = ["sample_charges", "sample_charges_brute"]


#: a finite "infinity": the kernel is compiled with fast-math (its min-reductions vectorise), which assumes
#: no infinities; every distance it handles is far below this
_FAR = 1e300


@njit(cache=True, boundscheck=False, fastmath=True, inline="always")
def _nearest_rays(c2, lo, hi, bound, best_c, best_j, k):  # pragma: no cover - compiled
    """The ``k`` smallest squared chords ``c2[lo:hi]`` at most ``bound`` into ``best_c`` (ascending) and their
    indices into ``best_j`` (-1: none), by insertion: only rays passing within r of the sample can count, and
    they rank before every other ray, so the k nearest of those are the near ones among the k nearest of all."""
    for q in range(k):
        best_c[q] = bound
        best_j[q] = -1
    for j in range(lo, hi):
        x = c2[j]
        if x <= best_c[k - 1]:
            q = k - 1
            while q > 0 and best_c[q - 1] > x:
                best_c[q] = best_c[q - 1]
                best_j[q] = best_j[q - 1]
                q -= 1
            best_c[q] = x
            best_j[q] = j


@njit(cache=True, boundscheck=False, fastmath=True, inline="always")
def _free_space(best_c, best_j, depth, ds, rm, k, tau, sigma, inv):  # pragma: no cover - compiled
    """The free-space charge of a sample ``ds`` from the camera, radius ``rm``: the nearest end, behind it, of
    the rays :func:`_nearest_rays` kept that pass within ``rm`` (0 when none does)."""
    behind = _FAR
    for q in range(k):
        if best_j[q] >= 0 and np.sqrt(best_c[q]) * ds <= rm:
            b = depth[best_j[q]] - ds
            if b < behind:
                behind = b
    if behind < _FAR:
        g = min(max(behind - rm - 2.0 * sigma, 0.0), tau)
        return g * g * inv
    return 0.0


@njit(cache=True, boundscheck=False, fastmath=True)
def _charges_brute(S, r, P, rays, depth, c, half, k, tau, sigma):  # pragma: no cover - compiled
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
            _nearest_rays(c2, 0, K, (r[m] / ds) ** 2, best_c, best_j, k)
        g = min(max(np.sqrt(dmin) - r[m], 0.0), tau)
        charge = g * g * inv
        if half:
            charge += _free_space(best_c, best_j, depth, ds, r[m], k, tau, sigma, inv)
        out[m] = charge
    return out


#: metres (and radians of chord) by which the slabs are widened, so that rounding never leaves out a point
#: that counts
_SLACK = 1e-6


@njit(cache=True, boundscheck=False)
def _widest(X):  # pragma: no cover - compiled
    """The column of ``X`` (K, 3) of the largest extent (0 when K = 0)."""
    best, axis = -1.0, 0
    for a in range(3):
        lo, hi = np.inf, -np.inf
        for j in range(X.shape[0]):
            lo = min(lo, X[j, a])
            hi = max(hi, X[j, a])
        if X.shape[0] and hi - lo > best:
            best, axis = hi - lo, a
    return axis


#: buckets of the sorted keys' lookup table (:func:`_buckets`)
_BUCKETS = 512


@njit(cache=True, boundscheck=False)
def _buckets(key):  # pragma: no cover - compiled
    """A lookup table over the sorted ``key`` (K,): ``(k0, scale, start (_BUCKETS + 1,))``, the entries of bucket
    ``b = floor((x − k0) · scale)`` being ``key[start[b]:start[b + 1]]``. Bucketing is monotone in x, so
    :func:`_run` can return a run (a little wider than asked) without a binary search."""
    K = key.shape[0]
    start = np.full(_BUCKETS + 1, K, np.int64)
    if K == 0:
        return 0.0, 0.0, start
    k0, span = key[0], key[K - 1] - key[0]
    scale = _BUCKETS / span if span > 0 else 0.0
    b = 0
    for j in range(K):
        bj = min(int((key[j] - k0) * scale), _BUCKETS - 1)
        while b <= bj:
            start[b] = j
            b += 1
    return k0, scale, start


@njit(cache=True, inline="always")
def _bucket(x, k0, scale):  # pragma: no cover - compiled
    v = (x - k0) * scale
    if v <= 0.0:
        return 0
    if v >= _BUCKETS - 1:
        return _BUCKETS - 1
    return int(v)


@njit(cache=True, inline="always")
def _run(k0, scale, start, lo, hi):  # pragma: no cover - compiled
    """Indices ``[i, j)`` of the sorted keys that hold every key in [lo, hi] (and perhaps a few more)."""
    return start[_bucket(lo, k0, scale)], start[_bucket(hi, k0, scale) + 1]


@njit(cache=True, boundscheck=False, fastmath=True, parallel=True)
def _charges(S, r, P, rays, depth, c, half, k, tau, sigma):  # pragma: no cover - compiled
    """:func:`_charges_brute`'s numbers, each sample visiting only the slabs of points and rays that can
    count (module docstring). The samples are shared out in chunks to Numba's threads; each sample's numbers
    are the same for every thread count."""
    M, K = S.shape[0], P.shape[0]
    out = np.empty(M)
    # the points sorted along their widest axis
    a = _widest(P)
    order = np.argsort(P[:, a])
    key = P[order, a].copy()
    k0, ks, kstart = _buckets(key)
    px, py, pz = P[order, 0].copy(), P[order, 1].copy(), P[order, 2].copy()
    # the rays (and their depths) sorted along their widest component
    ra = _widest(rays) if half else 0
    rorder = np.argsort(rays[:, ra]) if half else np.zeros(0, np.int64)
    rkey = rays[rorder, ra].copy()
    r0, rs, rstart = _buckets(rkey)
    qx, qy, qz = rays[rorder, 0].copy(), rays[rorder, 1].copy(), rays[rorder, 2].copy()
    dep = depth[rorder].copy() if half else np.zeros(0)
    chunks = (M + _CHUNK - 1) // _CHUNK
    for ch in prange(chunks):
        best_c = np.empty(k)
        best_j = np.empty(k, np.int64)
        c2 = np.empty(K)
        for m in range(ch * _CHUNK, min(M, (ch + 1) * _CHUNK)):
            out[m] = _one(S[m, 0], S[m, 1], S[m, 2], S[m, a], r[m], px, py, pz, k0, ks, kstart, qx, qy, qz, dep,
                          r0, rs, rstart, ra, c, half, k, tau, sigma, best_c, best_j, c2)
    return out


#: samples a thread takes at a time
_CHUNK = 256


@njit(cache=True, boundscheck=False, fastmath=True, inline="always")
def _one(sx, sy, sz, s_a, rm, px, py, pz, k0, ks, kstart, qx, qy, qz, dep, r0, rs, rstart, ra, c, half, k, tau,
         sigma, best_c, best_j, c2):  # pragma: no cover - compiled
    """One sample's charge (:func:`_charges`)."""
    inv = 1.0 / (2.0 * sigma * sigma)
    cut = rm + tau + _SLACK
    lo, hi = _run(k0, ks, kstart, s_a - cut, s_a + cut)
    dmin = _FAR
    for j in range(lo, hi):
        dx, dy, dz = px[j] - sx, py[j] - sy, pz[j] - sz
        dmin = min(dmin, dx * dx + dy * dy + dz * dz)
    g = min(max(np.sqrt(dmin) - rm, 0.0), tau)
    charge = g * g * inv
    if half:
        vx, vy, vz = sx - c[0], sy - c[1], sz - c[2]
        ds = np.sqrt(vx * vx + vy * vy + vz * vz)
        ux, uy, uz = vx / ds, vy / ds, vz / ds
        u_a = ux if ra == 0 else (uy if ra == 1 else uz)
        width = rm / ds + _SLACK
        lo, hi = _run(r0, rs, rstart, u_a - width, u_a + width)
        for j in range(lo, hi):
            ex, ey, ez = qx[j] - ux, qy[j] - uy, qz[j] - uz
            c2[j] = ex * ex + ey * ey + ez * ez
        _nearest_rays(c2, lo, hi, (rm / ds) ** 2, best_c, best_j, k)
        charge += _free_space(best_c, best_j, dep, ds, rm, k, tau, sigma, inv)
    return charge


def sample_charges(samples, radii, points, rays, depth, camera_centre, *, k: int, tau: float,
                   sigma: float, brute: bool = False) -> np.ndarray:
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
    if brute:
        return _charges_brute(S, r, P, R, dep, c, half, int(k), float(tau), float(sigma))
    from ..observation.threads import SMALL_WORK, step_threads, using_threads

    # a large call takes the step's threads (all of them on a quiet machine), a small one runs on one
    with using_threads(step_threads("auto") if len(S) * max(len(P), 1) >= SMALL_WORK else 1):
        return _charges(S, r, P, R, dep, c, half, int(k), float(tau), float(sigma))


def sample_charges_brute(samples, radii, points, rays, depth, camera_centre, *, k: int, tau: float,
                         sigma: float) -> np.ndarray:
    """:func:`sample_charges` by the plain pass over every point for every sample (the slabs' reference)."""
    return sample_charges(samples, radii, points, rays, depth, camera_centre, k=k, tau=tau, sigma=sigma,
                          brute=True)
