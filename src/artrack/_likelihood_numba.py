"""Compiled half-cylinder likelihood: exact, pruned by a uniform grid of the points.

Same mathematics as :func:`artrack.likelihood.skin_distance_squared` (see the
geometry there). Brute force visits every (particle, point, bone) triple; most
of them are useless because a point far from a bone cannot beat the cap τ².
The points are the same for every particle, so they are bucketed once per call
into a uniform grid (cells sorted so that the cells of one (ix, iy) column are
contiguous). For each particle and bone, only the cells that meet the bone's
bounding box grown by ``r_b + τ`` are visited: every point of the closed
cylinder lies within ``r_b`` of the segment, hence inside its bounding box
grown by ``r_b``, so a point outside the box grown by ``r_b + τ`` is farther
than τ from that bone's skin and its term is unchanged by the bone. The result
is exact, not an approximation.

Each particle keeps its own (K,) array of the smallest D² so far, initialised to
τ²; the log-likelihood is ``−Σ / (2σ²)``. The particles run in a ``prange``.

Inside the boxes a second, cheaper test rejects a pair before the exact distance:
a point more than ``r_b + τ`` from the bone's axis line, or more than τ beyond
either end along the axis, is farther than τ from the closed cylinder.

Precision: float64 throughout. (A float32 variant of the pair geometry was
tried: it was no faster in this scalar, branchy loop and its relative error
on the summed log-likelihood reached ~1.5e-5, over the 1e-5 the tests demand.)
Coordinates are shifted to the points' centroid first, which costs nothing
and keeps the subtractions small.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

_MAX_CELLS = 1 << 18


@njit(cache=True, fastmath=False, boundscheck=False, inline="always")
def _tail_d2(s, q2, x, L, r, all_visible):
    """D² from the point's bone coordinates (s along, q² across, x towards the camera)."""
    rho = np.sqrt(q2)
    e_ax = -s
    if s - L > e_ax:
        e_ax = s - L
    if e_ax < 0.0:
        e_ax = 0.0
    d_cap = s
    if L - s < d_cap:
        d_cap = L - s
    if d_cap < 0.0:
        d_cap = -d_cap
    if x >= 0.0 or all_visible:
        t = rho - r
        curved = e_ax * e_ax + t * t
        if t < 0.0:
            t = 0.0
        caps = d_cap * d_cap + t * t
    else:
        y2 = q2 - x * x
        if y2 < 0.0:
            y2 = 0.0
        t = np.sqrt(y2) - r
        xx = x * x
        curved = e_ax * e_ax + xx + t * t
        if t < 0.0:
            t = 0.0
        caps = d_cap * d_cap + xx + t * t
    return curved if curved < caps else caps


@njit(cache=True, parallel=True, fastmath=False, boundscheck=False)
def _kernel(starts, ends, radii, pts, cell_start, origin, h, nx, ny, nz, cam, tau, out):
    N = starts.shape[0]
    B = starts.shape[1]
    K = pts.shape[0]
    tau2 = tau * tau
    inv_h = 1.0 / h
    for n in prange(N):
        best = np.full(K, tau2)
        for b in range(B):
            ax = starts[n, b, 0]
            ay = starts[n, b, 1]
            az = starts[n, b, 2]
            ex = ends[n, b, 0] - ax
            ey = ends[n, b, 1] - ay
            ez = ends[n, b, 2] - az
            L = np.sqrt(ex * ex + ey * ey + ez * ez)
            if L < 1e-12:
                continue  # a degenerate bone carries no skin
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
            all_visible = vn < 1e-12
            if not all_visible:
                vx /= vn
                vy /= vn
                vz /= vn
            r = radii[b]
            grow = r + tau
            lo0 = min(ax, ax + ex) - grow
            hi0 = max(ax, ax + ex) + grow
            lo1 = min(ay, ay + ey) - grow
            hi1 = max(ay, ay + ey) + grow
            lo2 = min(az, az + ez) - grow
            hi2 = max(az, az + ez) + grow
            i0 = int(np.floor((lo0 - origin[0]) * inv_h))
            i1 = int(np.floor((hi0 - origin[0]) * inv_h))
            j0 = int(np.floor((lo1 - origin[1]) * inv_h))
            j1 = int(np.floor((hi1 - origin[1]) * inv_h))
            k0 = int(np.floor((lo2 - origin[2]) * inv_h))
            k1 = int(np.floor((hi2 - origin[2]) * inv_h))
            if i0 < 0:
                i0 = 0
            if j0 < 0:
                j0 = 0
            if k0 < 0:
                k0 = 0
            if i1 > nx - 1:
                i1 = nx - 1
            if j1 > ny - 1:
                j1 = ny - 1
            if k1 > nz - 1:
                k1 = nz - 1
            if i0 > i1 or j0 > j1 or k0 > k1:
                continue
            # Capsule test before the exact distance: a point farther than r + τ
            # from the axis, or more than τ beyond an end, cannot come nearer than τ.
            reach2 = grow * grow
            for i in range(i0, i1 + 1):
                for j in range(j0, j1 + 1):
                    base = (i * ny + j) * nz
                    first = cell_start[base + k0]
                    last = cell_start[base + k1 + 1]
                    for k in range(first, last):
                        dx = pts[k, 0] - ax
                        dy = pts[k, 1] - ay
                        dz = pts[k, 2] - az
                        s = dx * ux + dy * uy + dz * uz
                        if s < -tau or s > L + tau:
                            continue
                        q2 = dx * dx + dy * dy + dz * dz - s * s
                        if q2 > reach2:
                            continue
                        if q2 < 0.0:
                            q2 = 0.0
                        x = dx * vx + dy * vy + dz * vz
                        d2 = _tail_d2(s, q2, x, L, r, all_visible)
                        if d2 < best[k]:
                            best[k] = d2
        acc = 0.0
        for k in range(K):
            acc += best[k]
        out[n] = acc


def build_grid(points: np.ndarray, cell: float):
    """Bucket points (K, 3) into a uniform grid of cell size ``cell`` (m).

    Returns ``(sorted_points (K, 3), cell_start int64 (ncells + 1,),
    origin (3,), h, (nx, ny, nz))``; cells are ordered with z fastest.
    """
    lo = points.min(axis=0)
    hi = points.max(axis=0)
    h = float(cell)
    extent = hi - lo
    # Outliers far from the body could blow the grid up; coarsen until it fits.
    while np.prod(np.floor(extent / h) + 1) > _MAX_CELLS:
        h *= 1.5
    dims = (np.floor(extent / h) + 1).astype(np.int64)
    idx = np.minimum(np.floor((points - lo) / h).astype(np.int64), dims - 1)
    flat = (idx[:, 0] * dims[1] + idx[:, 1]) * dims[2] + idx[:, 2]
    order = np.argsort(flat, kind="stable")
    counts = np.bincount(flat, minlength=int(np.prod(dims)))
    cell_start = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=cell_start[1:])
    return (np.ascontiguousarray(points[order], dtype=np.float64), cell_start, lo.astype(np.float64), h,
            tuple(int(d) for d in dims))


def log_likelihood_pruned(starts, ends, radii, points, camera_centre, sigma, tau, cell: float | None = None):
    """(N,) log-likelihoods; inputs already validated (see :func:`artrack.likelihood.log_likelihood_segments`)."""
    # Shift everything to the points' centroid so float32 keeps ~1e-7 m.
    shift = points.mean(axis=0)
    pts = points - shift
    a = np.ascontiguousarray(starts - shift)
    e = np.ascontiguousarray(ends - shift)
    cam = np.asarray(camera_centre, dtype=np.float64) - shift
    grid_pts, cell_start, origin, h, (nx, ny, nz) = build_grid(pts, tau if cell is None else cell)
    out = np.empty(a.shape[0])
    _kernel(a, e, np.ascontiguousarray(radii, dtype=np.float64), grid_pts, cell_start, origin, h, nx, ny, nz,
            cam, float(tau), out)
    return -out / (2.0 * sigma * sigma)
