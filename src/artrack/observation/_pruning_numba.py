"""The compiled likelihood's set-up, once per call: the pruning of :mod:`._likelihood_numba`.

Given the validated segments and points, :func:`_prepare` shifts the coordinates to the points' centroid,
sorts the particles by their largest distance ``δ_nb`` from the mean segments, lays the bone parameters out
structure-of-arrays per task (sorted position ``i`` to task ``i % ntask``, padded with far-away dummies to a
multiple of :data:`_ALIGN`), and finds each point's candidate bones with the first sorted particle that can
matter (the bound and why it is exact: :mod:`._likelihood_numba`). It is one serial call: light, and parallel
loops would cost more in waiting than in work on a busy machine (:mod:`.threads`). Its loops are laid out to
vectorise (the point-to-mean-segment distances bones outer, points inner; the parameters from a contiguous
copy of each bone's end points, branches as selects), and it gives :func:`_prepare_reference`'s outputs bit
for bit (``tests/observation/test_prepare_numba.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

_FAR = 1e100     # where a degenerate bone (or a padding slot) is moved (its D² is then ~1e200 >> τ²)
_MARGIN = 1e-9   # m; slack on the pruning bound for its own rounding
_ALIGN = 8       # slots per task padded to, and suffix starts rounded down to, multiples of this
_NPAR = 10       # parameters per (bone, particle): midpoint (3), u (3), v (3), L/2
#: particles from which the candidate search starts in a bucket (below, a plain binary search is as fast)
_BUCKETS_FROM = 128


@njit(cache=True, parallel=True, fastmath=False, boundscheck=False)
def _prepare_reference(starts, ends, radii, points, camera_centre, taus, ntask, full):
    """Plain reference of :func:`_prepare` (the set-up before it was reorganised for speed; the same outputs).

    Everything the kernel needs, from the validated inputs.

    ``taus`` (K,) is each point's reach: τ, or τ √(1 + g_k) for the ray-weighted distance (which is at least
    the Euclidean one over √(1 + g_k)). Coordinates are shifted to the points' centroid. The particles are sorted by
    ``max_b δ_nb``; sorted position ``i`` goes to task ``i % ntask`` at slot
    ``i // ntask``, each task's slots padded with far-away dummies to a multiple
    of :data:`_ALIGN`. Returns ``(pts (K, 3), P (ntask, B, 10, Nt), order (N,),
    ncand (K,), cand_bone (K, B), cand_first (K, B))``: point ``k``'s candidate
    bones are ``cand_bone[k, :ncand[k]]``, each with the first sorted position
    that can matter.
    """
    N = starts.shape[0]
    B = starts.shape[1]
    K = points.shape[0]
    shift = np.zeros(3)
    for k in range(K):
        for j in range(3):
            shift[j] += points[k, j]
    for j in range(3):
        shift[j] /= K
    pts = np.empty((K, 3))
    for k in range(K):
        for j in range(3):
            pts[k, j] = points[k, j] - shift[j]
    cam = np.empty(3)
    for j in range(3):
        cam[j] = camera_centre[j] - shift[j]
    # Mean segment of every bone and δ_nb (translation-invariant: no shift needed).
    abar = np.zeros((B, 3))
    ebar = np.zeros((B, 3))
    for n in range(N):
        for b in range(B):
            for j in range(3):
                abar[b, j] += starts[n, b, j]
                ebar[b, j] += ends[n, b, j]
    for b in range(B):
        for j in range(3):
            abar[b, j] /= N
            ebar[b, j] /= N
    delta = np.empty((N, B))
    key = np.zeros(N)
    for n in prange(N):
        kk = 0.0
        for b in range(B):
            da = 0.0
            de = 0.0
            for j in range(3):
                t = starts[n, b, j] - abar[b, j]
                da += t * t
                t = ends[n, b, j] - ebar[b, j]
                de += t * t
            dd = np.sqrt(max(da, de))
            delta[n, b] = dd
            if dd > kk:
                kk = dd
        key[n] = kk
    for b in range(B):
        for j in range(3):
            abar[b, j] -= shift[j]
            ebar[b, j] -= shift[j]
    order = np.argsort(key)
    # Running maximum of δ_nb along the sorted order, per bone.
    runmax = np.empty((B, N))
    for b in range(B):
        m = 0.0
        for i in range(N):
            dd = delta[order[i], b]
            if dd > m:
                m = dd
            runmax[b, i] = m
    # Structure-of-arrays bone parameters in sorted order (same formulas as the reference).
    Nt = (N + ntask - 1) // ntask
    Nt = (Nt + _ALIGN - 1) // _ALIGN * _ALIGN
    P = np.zeros((ntask, B, _NPAR, Nt))
    for tk in range(ntask):
        for b in range(B):
            for j in range(3):
                for sl in range((N - tk + ntask - 1) // ntask, Nt):
                    P[tk, b, j, sl] = _FAR  # padding: dummies far from everything
    for i in prange(N):
        n = order[i]
        tk = i % ntask
        sl = i // ntask
        for b in range(B):
            ax = starts[n, b, 0] - shift[0]
            ay = starts[n, b, 1] - shift[1]
            az = starts[n, b, 2] - shift[2]
            ex = ends[n, b, 0] - shift[0] - ax
            ey = ends[n, b, 1] - shift[1] - ay
            ez = ends[n, b, 2] - shift[2] - az
            L = np.sqrt(ex * ex + ey * ey + ez * ez)
            if L < 1e-12:
                # no skin: far away, zero axis, zero camera direction
                P[tk, b, 0, sl] = _FAR
                P[tk, b, 1, sl] = _FAR
                P[tk, b, 2, sl] = _FAR
                continue
            ux = ex / L
            uy = ey / L
            uz = ez / L
            cx = cam[0] - ax
            cy = cam[1] - ay
            cz = cam[2] - az
            cs = cx * ux + cy * uy + cz * uz
            vx = cx - cs * ux
            vy = cy - cs * uy
            vz = cz - cs * uz
            vn = np.sqrt(vx * vx + vy * vy + vz * vz)
            if vn < 1e-12 or full:
                vx = 0.0  # every direction faces the camera: x = 0 -> camera side
                vy = 0.0
                vz = 0.0
            else:
                vx /= vn
                vy /= vn
                vz /= vn
            H = 0.5 * L
            P[tk, b, 0, sl] = ax + H * ux  # the midpoint of the bone
            P[tk, b, 1, sl] = ay + H * uy
            P[tk, b, 2, sl] = az + H * uz
            P[tk, b, 3, sl] = ux
            P[tk, b, 4, sl] = uy
            P[tk, b, 5, sl] = uz
            P[tk, b, 6, sl] = vx
            P[tk, b, 7, sl] = vy
            P[tk, b, 8, sl] = vz
            P[tk, b, 9, sl] = H
    # Candidate bones per point and the first sorted particle that can matter.
    ncand = np.zeros(K, dtype=np.int64)
    cand_bone = np.empty((K, B), dtype=np.int64)
    cand_first = np.empty((K, B), dtype=np.int64)
    for k in prange(K):
        zx = pts[k, 0]
        zy = pts[k, 1]
        zz = pts[k, 2]
        c = 0
        for b in range(B):
            wx = ebar[b, 0] - abar[b, 0]
            wy = ebar[b, 1] - abar[b, 1]
            wz = ebar[b, 2] - abar[b, 2]
            dx = zx - abar[b, 0]
            dy = zy - abar[b, 1]
            dz = zz - abar[b, 2]
            w2 = wx * wx + wy * wy + wz * wz
            t = 0.0
            if w2 > 0.0:
                t = (dx * wx + dy * wy + dz * wz) / w2
                if t < 0.0:
                    t = 0.0
                elif t > 1.0:
                    t = 1.0
            px = dx - t * wx
            py = dy - t * wy
            pz = dz - t * wz
            thr = np.sqrt(px * px + py * py + pz * pz) - radii[b] - taus[k] - _MARGIN
            if thr > runmax[b, N - 1]:
                continue  # farther than τ from this bone for every particle
            # first i with runmax[b, i] >= thr
            lo = 0
            hi = N - 1
            while lo < hi:
                mid = (lo + hi) // 2
                if runmax[b, mid] >= thr:
                    hi = mid
                else:
                    lo = mid + 1
            cand_bone[k, c] = b
            cand_first[k, c] = lo
            c += 1
        ncand[k] = c
    return pts, P, order, ncand, cand_bone, cand_first


@njit(cache=True, fastmath=False, boundscheck=False, error_model="numpy")
def _bone_parameters(P, starts, ends, shift, cam, order, full):
    """Fill ``P`` (ntask, B, 10, Nt), every slot written once: sorted position ``i`` at task ``i % ntask``,
    slot ``i // ntask`` (midpoint, u, v, L/2 of every bone, shifted by ``shift`` (3,)), the rest far-away
    dummies. The formulas are :func:`_prepare_reference`'s, its branches selects here: each bone's end points
    are gathered into a contiguous buffer first, so that the loop over the slots vectorises (the divisions by
    a zero length or a zero ``|v|`` are computed and then discarded, hence the NumPy error model)."""
    ntask = P.shape[0]
    B = P.shape[1]
    Nt = P.shape[3]
    N = order.shape[0]
    g = np.empty((6, Nt))  # one bone's shifted starts (rows 0-2) and ends (3-5), slot by slot
    AX = g[0]
    AY = g[1]
    AZ = g[2]
    EX = g[3]
    EY = g[4]
    EZ = g[5]
    c0 = cam[0]
    c1 = cam[1]
    c2 = cam[2]
    for tk in range(ntask):
        cnt = (N - tk + ntask - 1) // ntask  # slots of task tk that hold a particle
        for b in range(B):
            for sl in range(cnt):
                n = order[tk + sl * ntask]
                for j in range(3):
                    g[j, sl] = starts[n, b, j] - shift[j]
                    g[3 + j, sl] = ends[n, b, j] - shift[j]
            row = P[tk, b]
            R0 = row[0]
            R1 = row[1]
            R2 = row[2]
            R3 = row[3]
            R4 = row[4]
            R5 = row[5]
            R6 = row[6]
            R7 = row[7]
            R8 = row[8]
            R9 = row[9]
            for sl in range(cnt):
                ax = AX[sl]
                ay = AY[sl]
                az = AZ[sl]
                ex = EX[sl] - ax
                ey = EY[sl] - ay
                ez = EZ[sl] - az
                L = np.sqrt(ex * ex + ey * ey + ez * ez)
                ux = ex / L
                uy = ey / L
                uz = ez / L
                cx = c0 - ax
                cy = c1 - ay
                cz = c2 - az
                cs = cx * ux + cy * uy + cz * uz
                vx = cx - cs * ux
                vy = cy - cs * uy
                vz = cz - cs * uz
                vn = np.sqrt(vx * vx + vy * vy + vz * vz)
                flat = (vn < 1e-12) | full  # every direction faces the camera: x = 0 -> camera side
                vx = 0.0 if flat else vx / vn
                vy = 0.0 if flat else vy / vn
                vz = 0.0 if flat else vz / vn
                H = 0.5 * L
                deg = L < 1e-12  # no skin: far away, zero axis, zero camera direction
                R0[sl] = _FAR if deg else ax + H * ux  # the midpoint of the bone
                R1[sl] = _FAR if deg else ay + H * uy
                R2[sl] = _FAR if deg else az + H * uz
                R3[sl] = 0.0 if deg else ux
                R4[sl] = 0.0 if deg else uy
                R5[sl] = 0.0 if deg else uz
                R6[sl] = 0.0 if deg else vx
                R7[sl] = 0.0 if deg else vy
                R8[sl] = 0.0 if deg else vz
                R9[sl] = 0.0 if deg else H
            for j in range(3):
                for sl in range(cnt, Nt):
                    row[j, sl] = _FAR  # padding: dummies far from everything
            for j in range(3, _NPAR):
                for sl in range(cnt, Nt):
                    row[j, sl] = 0.0


@njit(cache=True, fastmath=False, boundscheck=False, error_model="numpy")
def _thresholds(ptsT, abar, ebar, radii, taus):
    """``thr`` (B, K): ``dist(z_k, S̄_b) − r_b − τ_k`` less the margin, bones outer and points inner (the
    loop vectorises), from the points ``ptsT`` (3, K) and the mean segments ``abar``, ``ebar`` (B, 3)."""
    K = ptsT.shape[1]
    B = abar.shape[0]
    thr = np.empty((B, K))
    X = ptsT[0]
    Y = ptsT[1]
    Z = ptsT[2]
    for b in range(B):
        a0 = abar[b, 0]
        a1 = abar[b, 1]
        a2 = abar[b, 2]
        wx = ebar[b, 0] - a0
        wy = ebar[b, 1] - a1
        wz = ebar[b, 2] - a2
        w2 = wx * wx + wy * wy + wz * wz
        along = w2 > 0.0  # else the mean segment is a point: t = 0
        r = radii[b]
        row = thr[b]
        for k in range(K):
            dx = X[k] - a0
            dy = Y[k] - a1
            dz = Z[k] - a2
            t = (dx * wx + dy * wy + dz * wz) / w2
            t = 0.0 if t < 0.0 else t
            t = 1.0 if t > 1.0 else t
            t = t if along else 0.0
            px = dx - t * wx
            py = dy - t * wy
            pz = dz - t * wz
            row[k] = np.sqrt(px * px + py * py + pz * pz) - r - taus[k] - _MARGIN
    return thr


@njit(cache=True, fastmath=False, boundscheck=False, error_model="numpy")
def _buckets(runmax, M):
    """Per bone, ``M`` equal buckets over ``[runmax[b, 0], runmax[b, N − 1]]``: ``(edges (B, M + 1), first
    (B, M + 1), lo (B,), scale (B,), usable (B,))``, ``first[b, j]`` the first position ``i`` with
    ``runmax[b, i] >= edges[b, j]`` (N if none; one merge pass). The edges are non-decreasing and at most the
    last value; a bone whose range is empty or infinite is not ``usable`` (searched without buckets)."""
    B = runmax.shape[0]
    N = runmax.shape[1]
    edges = np.empty((B, M + 1))
    first = np.empty((B, M + 1), dtype=np.int64)
    lo = np.empty(B)
    scale = np.empty(B)
    usable = np.empty(B, dtype=np.bool_)
    for b in range(B):
        a = runmax[b, 0]
        z = runmax[b, N - 1]
        w = z - a
        ok = w > 0.0 and w < np.inf
        usable[b] = ok
        lo[b] = a
        scale[b] = M / w if ok else 0.0
        for j in range(M):
            edges[b, j] = min(a + j * (w / M), z) if ok else a
        edges[b, M] = z
        i = 0
        for j in range(M + 1):
            e = edges[b, j]
            while i < N and not (runmax[b, i] >= e):
                i += 1
            first[b, j] = i
    return edges, first, lo, scale, usable


@njit(cache=True, fastmath=False, boundscheck=False)
def _candidates(thr, runmax):
    """``(ncand (K,), cand_bone (K, B), cand_first (K, B))`` from ``thr`` (B, K) and ``runmax`` (B, N): the
    bones with ``thr <= runmax[b, N − 1]`` in increasing order, each with the first sorted position ``i`` with
    ``runmax[b, i] >= thr``, or ``N − 1`` if none: the positions of :func:`_prepare_reference`'s binary search
    (a NaN ``thr``, from coordinates whose squares overflow, included).

    After a look at ``i = 0`` (about half the pairs), a binary search; from :data:`_BUCKETS_FROM` particles on
    it is confined to the one bucket of :func:`_buckets` (as many as the particles) that holds ``thr``, found by
    arithmetic and checked against the stored edges: fewer unpredictable steps per pair. Both give the same
    positions (the first position of a value is non-decreasing in the value)."""
    B = thr.shape[0]
    K = thr.shape[1]
    N = runmax.shape[1]
    M = 1
    while M < N:
        M *= 2
    bucketed = N >= _BUCKETS_FROM
    edges, bfirst, blo, bscale, usable = _buckets(runmax, M if bucketed else 1)
    ncand = np.empty(K, dtype=np.int64)
    cand_bone = np.empty((K, B), dtype=np.int64)
    cand_first = np.empty((K, B), dtype=np.int64)
    for k in range(K):
        c = 0
        for b in range(B):
            t = thr[b, k]
            if t > runmax[b, N - 1]:
                continue  # farther than τ from this bone for every particle
            lo = 0
            if not (runmax[b, 0] >= t):  # else every particle can matter
                lo = min(1, N - 1)
                hi = N - 1
                if bucketed and usable[b]:
                    x = (t - blo[b]) * bscale[b]
                    x = x if x > 0.0 else 0.0  # (a NaN too)
                    x = x if x < M - 1 else M - 1.0
                    j = int(x)
                    while j > 0 and t < edges[b, j]:
                        j -= 1
                    while j < M - 1 and t > edges[b, j + 1]:
                        j += 1
                    lo = bfirst[b, j]  # edges[b, j] <= t <= edges[b, j + 1]: the answer lies between
                    hi = min(bfirst[b, j + 1], N - 1)
                while lo < hi:
                    mid = (lo + hi) // 2
                    if runmax[b, mid] >= t:
                        hi = mid
                    else:
                        lo = mid + 1
                lo = lo if t == t else N - 1
            cand_bone[k, c] = b
            cand_first[k, c] = lo
            c += 1
        ncand[k] = c
    return ncand, cand_bone, cand_first


@njit(cache=True, fastmath=False, boundscheck=False)
def _prepare(starts, ends, radii, points, camera_centre, taus, ntask, full):
    """Everything the kernel needs, from the validated inputs: :func:`_prepare_reference`'s outputs, bit for
    bit, serially (the call is small: a parallel loop would cost more in waiting than in work) and with loops
    that vectorise (the candidate distances bones outer, points inner; ``P`` written once).

    ``taus`` (K,) is each point's reach. Returns ``(pts (K, 3), P (ntask, B, 10, Nt), order (N,), ncand (K,),
    cand_bone (K, B), cand_first (K, B))``: point ``k``'s candidate bones are ``cand_bone[k, :ncand[k]]``,
    each with the first sorted position that can matter (the slots beyond ``ncand[k]`` are unset).
    """
    N = starts.shape[0]
    B = starts.shape[1]
    K = points.shape[0]
    shift = np.zeros(3)
    for k in range(K):
        for j in range(3):
            shift[j] += points[k, j]
    for j in range(3):
        shift[j] /= K
    pts = np.empty((K, 3))
    ptsT = np.empty((3, K))
    for k in range(K):
        for j in range(3):
            z = points[k, j] - shift[j]
            pts[k, j] = z
            ptsT[j, k] = z
    cam = np.empty(3)
    for j in range(3):
        cam[j] = camera_centre[j] - shift[j]
    # Mean segment of every bone (each coordinate summed over the particles in order) and δ_nb.
    abar = np.zeros((B, 3))
    ebar = np.zeros((B, 3))
    for n in range(N):
        for b in range(B):
            for j in range(3):
                abar[b, j] += starts[n, b, j]
                ebar[b, j] += ends[n, b, j]
    for b in range(B):
        for j in range(3):
            abar[b, j] /= N
            ebar[b, j] /= N
    delta = np.empty((N, B))
    key = np.empty(N)
    for n in range(N):
        for b in range(B):
            t0 = starts[n, b, 0] - abar[b, 0]
            t1 = starts[n, b, 1] - abar[b, 1]
            t2 = starts[n, b, 2] - abar[b, 2]
            s0 = ends[n, b, 0] - ebar[b, 0]
            s1 = ends[n, b, 1] - ebar[b, 1]
            s2 = ends[n, b, 2] - ebar[b, 2]
            da = 0.0 + t0 * t0 + t1 * t1 + t2 * t2  # the reference's sums, term by term from 0
            de = 0.0 + s0 * s0 + s1 * s1 + s2 * s2
            delta[n, b] = np.sqrt(max(da, de))
        kk = 0.0
        for b in range(B):
            dd = delta[n, b]
            if dd > kk:
                kk = dd
        key[n] = kk
    for b in range(B):
        for j in range(3):
            abar[b, j] -= shift[j]
            ebar[b, j] -= shift[j]
    order = np.argsort(key)
    runmax = np.empty((B, N))
    for b in range(B):
        m = 0.0
        for i in range(N):
            dd = delta[order[i], b]
            if dd > m:
                m = dd
            runmax[b, i] = m
    Nt = (N + ntask - 1) // ntask
    Nt = (Nt + _ALIGN - 1) // _ALIGN * _ALIGN
    P = np.empty((ntask, B, _NPAR, Nt))
    _bone_parameters(P, starts, ends, shift, cam, order, full)
    ncand, cand_bone, cand_first = _candidates(_thresholds(ptsT, abar, ebar, radii, taus), runmax)
    return pts, P, order, ncand, cand_bone, cand_first
