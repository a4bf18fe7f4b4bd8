"""Compiled half-cylinder likelihood: exact, pruned once per call, vectorised over particles.

Same mathematics as :func:`artrack.observation.likelihood.skin_distance_squared` (see the
geometry there). Brute force visits every (particle, point, bone) triple; most
of them are useless because a point far from a bone cannot beat the cap τ².

Why particles, not points, are the inner loop
---------------------------------------------
The particles of one call are samples around one pose, so bone ``b`` of every
particle lies near the *mean segment* ``S̄_b`` (from the mean start ``ā_b`` to
the mean end ``ē_b``). Let ``δ_nb = max(|a_nb − ā_b|, |e_nb − ē_b|)``. Every
point ``a + t (e − a)``, ``t ∈ [0, 1]``, of particle ``n``'s segment lies within
``(1 − t)|a_nb − ā_b| + t |e_nb − ē_b| ≤ δ_nb`` of the point with the same ``t``
on ``S̄_b``, so for any point ``z``

    dist(z, S_nb) ≥ dist(z, S̄_b) − δ_nb.

Every point of the closed half-cylinder skin lies within ``r_b`` of its segment,
so ``D_nb(z) ≥ dist(z, S_nb) − r_b``. Hence when
``dist(z, S̄_b) − r_b − τ > δ_nb`` the point is farther than τ from particle
``n``'s bone ``b`` and that bone cannot lower the capped term ``min(D², τ²)``.

The kernel uses this twice, once per call:

* **Candidate bones per point.** The pair ``(z_k, b)`` is kept only if
  ``thr_kb = dist(z_k, S̄_b) − r_b − τ`` is ≤ ``max_n δ_nb``; the others are
  skipped for every particle.
* **A suffix of the particles per pair.** The particles are sorted once by
  ``max_b δ_nb`` and, per bone, the running maximum ``M_b[i]`` of ``δ_nb`` over
  the first ``i + 1`` sorted particles is kept (non-decreasing). A particle at
  sorted position ``i`` with ``M_b[i] < thr_kb`` has ``δ_nb < thr_kb``, so only
  positions from the first ``i`` with ``M_b[i] ≥ thr_kb`` on are evaluated (a
  binary search).

The skipped triples all satisfy the bound above, so the result is exact, not an
approximation (a margin of 1e-9 m covers the rounding of the bound itself).

What remains is, per point, a loop over its candidate bones and, inside, a
loop over a contiguous range of particles whose bone parameters (midpoint
``m = a + (L/2) u``, axis ``u``, camera direction ``v``, half-length ``L/2``)
are stored structure-of-arrays, bone by bone, in the sorted order. With
``h = (z − m)·u = s − L/2`` the end terms are ``e_ax = max(|h| − L/2, 0)`` and
``d_cap = ||h| − L/2|``; with ``x_n = min(x, 0)`` (0 on the camera side) the
radial term is ``t = √max(ρ² − x_n², 0) − r`` (``ρ − r`` on the camera side,
``y − r`` on the hidden side) and ``D² = x_n² + min(e_ax² + t², d_cap² + max(t, 0)²)``
— the reference's formulas, rearranged without changing their values. That
loop has no branches and one square root, so LLVM vectorises it (4 doubles a
lane group). Each particle's running minimum over the point's bones is kept in
a buffer and then added to its sum. The sorted particles are dealt
round-robin to one task per thread (position ``i`` to task ``i % T``), so every
task holds a sorted sequence (the suffix pruning applies to it) and shares the
heavier, high-``δ`` end; each task's sequence is padded with far-away dummy
particles to a multiple of 8, and suffix starts are rounded down to a multiple
of 8 (evaluating a few more particles is harmless), so the vector loops have
no scalar remainders. The set-up (shift, sort, parameter fill, candidate
search, :func:`_prepare`) is one serial compiled call: it is light, and parallel loops would cost more in
waiting than in work on a busy machine (:mod:`.threads`). Its loops are laid out to vectorise (the
point-to-mean-segment distances bones outer, points inner; the parameters from a contiguous copy of each
bone's end points, branches as selects) and it gives :func:`_prepare_reference`'s outputs bit for bit
(``tests/observation/test_prepare_numba.py``).

The full-cylinder skin (``full=True``) is the same kernel with every camera
direction ``v`` set to 0: then ``x = 0`` and the camera-side formula (the
distance to the closed cylinder) applies to every point, as in the reference.

The depth noise along the rays (``gain`` given: :func:`_kernel_ray`) is the same loop with each point's
unit ray and gain g_k, and the reference's ray-weighted terms (the entry into the wall, the tangent planes,
the hidden side's silhouette lines in the noise's metric), every term computed and the right one selected
(no branches, safe denominators). Its pruning reach is τ √(1 + g_k) per point (every weighted term is at
least the Euclidean one over 1 + g_k), so it stays exact.

Degenerate bones (length < 1e-12 m) carry no skin: their midpoint is moved to
1e100 m with zero axis and camera direction, which makes their D² ~1e200, far
above τ², without a branch. When the camera centre is on a bone's axis line,
``v = 0``, so ``x = 0`` and the camera-side formula applies, as in the reference.

Precision: float64 by default; ``fastmath`` is limited to contracting
multiply–adds into FMAs (no reassociation, no NaN/inf assumptions), which
changes results only at the rounding level (~1e-13 relative against the
reference). Coordinates are shifted to the points' centroid first, which costs
nothing and keeps the subtractions small. The per-particle sums are over the
points in input order, as in the reference.

Single precision (``single_precision=True``, the default pipeline's choice: ``TrackConfig.precision``) runs
the same kernel on float32 bone parameters, points and radii (:func:`single`), twice the lanes a vector: the
pruning and every sum stay float64, and the distances' rounding (about 1e-7 m, against centimetres of sensor
noise) moves a log-likelihood by about 1e-5 nats, not by the 1e-13 relative the float64 kernel keeps to the
reference (``tests/observation/test_likelihood_single.py``); the depth noise's kernel likewise.
"""

from __future__ import annotations

import numpy as np
import numba
from numba import njit, prange

from .threads import threads_for, using_threads

_FAR = 1e100     # where a degenerate bone (or a padding slot) is moved (its D² is then ~1e200 >> τ²)
_MARGIN = 1e-9   # m; slack on the pruning bound for its own rounding
_ALIGN = 8       # slots per task padded to, and suffix starts rounded down to, multiples of this
_NPAR = 10       # parameters per (bone, particle): midpoint (3), u (3), v (3), L/2
#: particles from which the candidate search starts in a bucket (below, a plain binary search is as fast)
_BUCKETS_FROM = 128

_FASTMATH = {"contract"}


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


#: where :func:`single` moves the far-away dummies and skinless bones (:data:`_FAR` overflows float32; the
#: squared distances from here, ~1e36, still fit in it and stay far above any τ²)
_FAR_SINGLE = 1e18


@njit(cache=True, boundscheck=False)
def single(P):
    """The bone parameters ``P`` of :func:`_prepare` in float32, the dummies moved to :data:`_FAR_SINGLE`."""
    out = np.empty(P.shape, np.float32)
    flat, of = P.reshape(-1), out.reshape(-1)
    for i in range(flat.shape[0]):
        v = flat[i]
        of[i] = _FAR_SINGLE if v > 1e30 else (-_FAR_SINGLE if v < -1e30 else v)
    return out


@njit(cache=True, inline="always")
def _first_slot(f, tk, ntask):
    """The first slot of task ``tk`` at sorted position >= ``f``, rounded down to a multiple of
    :data:`_ALIGN` (evaluating a few more particles is harmless)."""
    g0 = (f - tk + ntask - 1) // ntask if f > tk else 0
    return g0 // _ALIGN * _ALIGN


@njit(cache=True, inline="always")
def _scatter(acc, order, tk, ntask, scale, out):
    """Task ``tk``'s sums (slot j = sorted position tk + j·ntask) into ``out`` in the input order, scaled."""
    N = out.shape[0]
    for j in range(acc.shape[0]):
        i = tk + j * ntask
        if i < N:
            out[order[i]] = scale * acc[j]


@njit(cache=True, parallel=True, fastmath=_FASTMATH, boundscheck=False)
def _kernel(P, radii, pts, ncand, cand_bone, cand_first, order, tau2, scale, out):
    """``out[n] = scale · Σ_k min(D², τ²)`` for every particle ``n``. Generic in the precision of ``P``, ``radii``,
    ``pts`` and ``tau2`` (all float64, or all float32: :func:`single`); the sums are float64 either way."""
    ntask = P.shape[0]
    zero = tau2 - tau2  # 0 in the inputs' precision (a float64 literal would promote float32 work)
    Nt = P.shape[3]
    K = pts.shape[0]
    for tk in prange(ntask):
        acc = np.zeros(Nt)
        tmp = np.empty(Nt, dtype=pts.dtype)
        for k in range(K):
            zx = pts[k, 0]
            zy = pts[k, 1]
            zz = pts[k, 2]
            for i in range(Nt):
                tmp[i] = tau2
            for c in range(ncand[k]):
                g0 = _first_slot(cand_first[k, c], tk, ntask)
                b = cand_bone[k, c]
                r = radii[b]
                # Views from g0 on, so that the loop index starts at 0 and is provably
                # non-negative (no wraparound select): the loop then vectorises.
                Mx = P[tk, b, 0, g0:]
                My = P[tk, b, 1, g0:]
                Mz = P[tk, b, 2, g0:]
                Ux = P[tk, b, 3, g0:]
                Uy = P[tk, b, 4, g0:]
                Uz = P[tk, b, 5, g0:]
                Vx = P[tk, b, 6, g0:]
                Vy = P[tk, b, 7, g0:]
                Vz = P[tk, b, 8, g0:]
                Hh = P[tk, b, 9, g0:]
                tm = tmp[g0:]
                for i in range(Nt - g0):
                    dx = zx - Mx[i]
                    dy = zy - My[i]
                    dz = zz - Mz[i]
                    h = dx * Ux[i] + dy * Uy[i] + dz * Uz[i]   # s − L/2
                    q2 = dx * dx + dy * dy + dz * dz - h * h        # ρ²
                    x = dx * Vx[i] + dy * Vy[i] + dz * Vz[i]
                    # camera side (x >= 0): xn = 0, t = ρ − r; hidden side: xn = x,
                    # t = y − r with y² = ρ² − x² (clamped at 0 as in the reference)
                    xn = min(x, zero)
                    xx = xn * xn
                    t = np.sqrt(max(q2 - xx, zero)) - r
                    tp = max(t, zero)
                    g = abs(h) - Hh[i]        # −d_cap inside [0, L], e_ax beyond an end
                    ep = max(g, zero)
                    d2 = xx + min(ep * ep + t * t, g * g + tp * tp)
                    tm[i] = min(tm[i], d2)
            for i in range(Nt):
                acc[i] += tmp[i]
        _scatter(acc, order, tk, ntask, scale, out)


@njit(cache=True, parallel=True, fastmath=_FASTMATH, boundscheck=False)
def _kernel_ray(P, radii, pts, rays, gain, ncand, cand_bone, cand_first, order, tau2, scale, out, consts):
    """:func:`_kernel` with the depth noise along each point's ray (``rays`` (K, 3) unit, ``gain`` (K,)): the
    reference's ray-weighted distance (:func:`artrack.observation.likelihood.skin_distance_squared`), rearranged
    from the bone's midpoint as in :func:`_kernel` (``s = h + L/2``)."""
    # the constants in the inputs' precision (float64 literals would promote float32 work); ``consts`` gives the
    # guards (1e-12, the smallest denominator, 1e-6, inf) in that precision: :func:`log_likelihood_pruned`
    zero = tau2 - tau2
    one = zero + 1
    two = one + one
    eps_side, tiny, eps_m, inf = consts[0], consts[1], consts[2], consts[3]
    ntask = P.shape[0]
    Nt = P.shape[3]
    K = pts.shape[0]
    for tk in prange(ntask):
        acc = np.zeros(Nt)
        tmp = np.empty(Nt, dtype=pts.dtype)
        for k in range(K):
            zx = pts[k, 0]
            zy = pts[k, 1]
            zz = pts[k, 2]
            wx = rays[k, 0]
            wy = rays[k, 1]
            wz = rays[k, 2]
            gk = gain[k]
            beta = gk / (one + gk)
            inv1g = one / (one + gk)
            for i in range(Nt):
                tmp[i] = tau2
            for c in range(ncand[k]):
                g0 = _first_slot(cand_first[k, c], tk, ntask)
                b = cand_bone[k, c]
                r = radii[b]
                Mx = P[tk, b, 0, g0:]
                My = P[tk, b, 1, g0:]
                Mz = P[tk, b, 2, g0:]
                Ux = P[tk, b, 3, g0:]
                Uy = P[tk, b, 4, g0:]
                Uz = P[tk, b, 5, g0:]
                Vx = P[tk, b, 6, g0:]
                Vy = P[tk, b, 7, g0:]
                Vz = P[tk, b, 8, g0:]
                Hh = P[tk, b, 9, g0:]
                tm = tmp[g0:]
                for i in range(Nt - g0):
                    H = Hh[i]
                    dx = zx - Mx[i]
                    dy = zy - My[i]
                    dz = zz - Mz[i]
                    h = dx * Ux[i] + dy * Uy[i] + dz * Uz[i]
                    q2 = dx * dx + dy * dy + dz * dz - h * h
                    x = dx * Vx[i] + dy * Vy[i] + dz * Vz[i]
                    uw = wx * Ux[i] + wy * Uy[i] + wz * Uz[i]
                    vw = wx * Vx[i] + wy * Vy[i] + wz * Vz[i]
                    dw = dx * wx + dy * wy + dz * wz            # from the midpoint
                    qw = dw - h * uw
                    # branch-free (selects, safe denominators), so that the loop vectorises
                    fr = one if x >= zero else zero             # camera side
                    xn = min(x, zero)
                    xx = xn * xn
                    side2 = max(q2 - xx, zero)
                    side = np.sqrt(side2)                       # ρ on the camera side, y on the hidden side
                    t = side - r
                    tp = max(t, zero)
                    g = abs(h) - H
                    ep = max(g, zero)
                    sg = one if h >= zero else -one
                    has_side = one if side > eps_side else zero
                    inv_side = has_side / max(side, eps_side)
                    pw = (qw - xn * vw) * inv_side
                    wall = xx + ep * ep + t * t
                    cap = xx + g * g + tp * tp
                    rw_wall = sg * ep * uw + xn * vw + t * pw
                    rw_cap = sg * g * uw + xn * vw + tp * pw
                    den = cap + gk * rw_cap * rw_cap
                    cap_w = cap * cap / max(den, tiny) if den > zero else zero
                    den = wall + gk * rw_wall * rw_wall
                    wall_f = wall * wall / max(den, tiny) if den > zero else zero
                    # the hidden side: the nearer silhouette line, in the noise's metric (the reference's formula)
                    s = h + H
                    ow = r * (qw - x * vw) * inv_side
                    e0w = dw + H * uw - ow
                    e0e0 = s * s + x * x + t * t
                    uMu = one - beta * uw * uw
                    uMe = s - beta * uw * e0w
                    sl = min(max(uMe / uMu, zero), two * H)
                    wall_b = max(e0e0 - beta * e0w * e0w - two * sl * uMe + sl * sl * uMu, zero)
                    wall_w = wall_f if fr > 0.0 else wall_b
                    d2 = min(wall_w, cap_w)
                    # the entry of the point's ray into the wall
                    m2 = max(one - uw * uw, zero)
                    m = np.sqrt(m2)
                    ok = m > eps_m
                    inv_m = one / max(m, eps_m)
                    along = qw * inv_m
                    lat2 = q2 - along * along
                    delta = (along + np.sqrt(max(r * r - lat2, zero))) * inv_m
                    sh = s - delta * uw
                    hit = ok and lat2 <= r * r and sh >= zero and sh <= two * H
                    entry = delta * delta * inv1g
                    kept = d2 if fr > zero else inf
                    d2 = min(kept, entry) if hit else d2
                    tm[i] = min(tm[i], d2)
            for i in range(Nt):
                acc[i] += tmp[i]
        _scatter(acc, order, tk, ntask, scale, out)


#: :func:`_kernel_ray`'s guards (a side length, the smallest denominator, a ray's sine, infinity) in float64 and
#: in float32 (whose smallest normal number is about 1.2e-38)
_RAY_CONSTS = np.array([1e-12, 1e-300, 1e-6, np.inf])
_RAY_CONSTS_SINGLE = np.array([1e-12, 1e-37, 1e-6, np.inf], dtype=np.float32)


def log_likelihood_pruned(starts, ends, radii, points, camera_centre, sigma, tau, full=False, gain=None,
                          rays=None, single_precision=False):
    """(N,) log-likelihoods; inputs already validated (see :func:`artrack.observation.likelihood.log_likelihood_segments`).

    ``gain`` (K,): the depth noise's variance along each point's ray over σ² (the ray-weighted distance;
    :func:`artrack.observation.likelihood.ray_gains`), or None for the paper's distance; then ``rays`` (K, 3) are
    the points' unit rays from the camera centre (:func:`artrack.observation.likelihood.unit_rays`).
    ``single_precision``: the distances in float32 (the pruning and the sums stay float64)."""
    N = starts.shape[0]
    K = points.shape[0]
    if N == 0 or K == 0:
        return np.zeros(N)  # no particles, or no evidence
    threads = threads_for(N * K)  # a small call runs on one thread (.threads); the numbers are the same
    ntask = max(1, min(numba.get_num_threads() if threads is None else threads, N))
    r = np.ascontiguousarray(radii, dtype=np.float64)
    taus = np.full(K, float(tau)) if gain is None else float(tau) * np.sqrt(1.0 + np.asarray(gain, np.float64))
    pts, P, order, ncand, cand_bone, cand_first = _prepare(  # serial: the set-up is light
        np.ascontiguousarray(starts, dtype=np.float64), np.ascontiguousarray(ends, dtype=np.float64), r,
        np.ascontiguousarray(points, dtype=np.float64), np.ascontiguousarray(camera_centre, dtype=np.float64),
        taus, ntask, bool(full))
    out = np.empty(N)
    scale = -1.0 / (2.0 * sigma * sigma)
    with using_threads(threads):
        if gain is None and single_precision:
            _kernel(single(P), r.astype(np.float32), pts.astype(np.float32), ncand, cand_bone, cand_first, order,
                    np.float32(float(tau) * float(tau)), scale, out)
        elif gain is None:
            _kernel(P, r, pts, ncand, cand_bone, cand_first, order, float(tau) * float(tau), scale, out)
        elif single_precision:
            _kernel_ray(single(P), r.astype(np.float32), pts.astype(np.float32),
                        np.ascontiguousarray(rays, dtype=np.float32), np.ascontiguousarray(gain, dtype=np.float32),
                        ncand, cand_bone, cand_first, order, np.float32(float(tau) * float(tau)), scale, out,
                        _RAY_CONSTS_SINGLE)
        else:
            _kernel_ray(P, r, pts, np.ascontiguousarray(rays, dtype=np.float64),
                        np.ascontiguousarray(gain, dtype=np.float64), ncand, cand_bone, cand_first, order,
                        float(tau) * float(tau), scale, out, _RAY_CONSTS)
    return out
