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
search) is :mod:`._pruning_numba`.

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

from ._pruning_numba import _ALIGN, _prepare
from .threads import threads_for, using_threads

_FASTMATH = {"contract"}


#: where :func:`single` moves the far-away dummies and skinless bones (:data:`._pruning_numba._FAR` overflows float32; the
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
    # the kernels' inputs in the chosen precision (the set-up, the pruning and the sums stay float64)
    dt = np.float32 if single_precision else np.float64
    if single_precision:
        P, r, pts = single(P), r.astype(dt), pts.astype(dt)
    tau2 = dt(float(tau) * float(tau))
    with using_threads(threads):
        if gain is None:
            _kernel(P, r, pts, ncand, cand_bone, cand_first, order, tau2, scale, out)
        else:
            _kernel_ray(P, r, pts, np.ascontiguousarray(rays, dtype=dt), np.ascontiguousarray(gain, dtype=dt),
                        ncand, cand_bone, cand_first, order, tau2, scale, out,
                        _RAY_CONSTS_SINGLE if single_precision else _RAY_CONSTS)
    return out
