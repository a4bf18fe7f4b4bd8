"""Finding a person in raw point clouds: the floor, the up axis, the body's cluster, its height.

The first half of a start from the clouds alone (the pose search is
:mod:`artrack.initialisation.start`). Units: metres; clouds (K, 3).

1. **Downsampling** (:func:`voxel_downsample`). Real sensors give 15,000–75,000
   points a frame; the tracker's likelihood is linear in K and the points of
   one voxel are redundant, so every cloud is reduced to the centroids of the
   occupied cells of a voxel grid whose cell size is chosen (a few secant
   steps on the cell size: a surface's cell count falls as h⁻²) to leave about
   ``max_points`` (default :data:`DEFAULT_MAX_POINTS` = 1500) cells. A cloud
   already below the target is left as it is.
2. **Up axis and floor** (:func:`find_floor`). RANSAC planes (three random
   points, inliers within 3 cm); the floor is the *lowest large plane*: a
   plane holding at least 10 % of the points whose normal is within 25° of a
   coordinate axis, with 90 % of the points farther than 8 cm from it on one
   side — that side is up — reaching at least 0.8 m above it (a person's front
   seen by one camera is a large, nearly flat patch too, but nothing stands
   on it), and with something upright on it: one of the three largest
   clusters off the plane has its long axis within 45° of the normal (a
   person in front of a wall is not lying on the wall). When a Y-normal and a Z-normal plane both qualify (a floor
   and a wall), the one along whose normal the other points extend farthest
   wins (a standing person is taller than deep). No such plane (fused Kinect
   clouds are usually cropped above the floor): +Y or +Z (the convention of
   both Y-up and Z-up data), whichever shows a standing person (a
   person-sized cluster, the taller against its width;
   ``artrack.initialisation.start._up_from_person``), else the one nearest
   to the cloud's largest principal axis (:func:`principal_up`). A shape has
   no sense: which way along that axis is up (+Y, or −Y as in a camera's own
   frame: x right, y down, z forward) the body's fit decides
   (:func:`artrack.initialisation.upright.up_sense`). A floor gives both: its
   normal's sign is the side the points are on. ``up=`` overrides all of
   this ("y", "z", "-y", "-z").
3. **Canonical frame.** Everything downstream works in a frame whose +Y is up
   (the tracking model's convention): :func:`up_rotation` is the rotation
   ``R`` with ``R @ up = +Y`` (the identity for Y-up data), applied as
   ``points @ R.T``.
4. **The person** (:func:`find_person`). The points above the floor (2 cm
   clearance) are linked when closer than ``link`` (10 cm, after a 3 cm voxel
   reduction) by a KD-tree (:class:`scipy.spatial.cKDTree`), and the connected
   components are judged: a person is 0.8–2.4 m tall (children of 1.0 m to
   adults of 2.0 m, with room for noise and raised arms), at most 2.6 m across
   (arms spread), and not a filled rectangle (seen face-on, a piece of wall
   fills its outline and is as wide at the top as in the middle; a person
   fills less than :data:`MAX_FILL` of it or is narrower at the head, see
   :func:`_fill`, and its points lie within :data:`MAX_WALL_THICKNESS` of a
   vertical plane; a person in profile with hanging arms fills its outline and
   has a head as deep as its chest, but a body is not flat). The largest such component is the
   person; stray points, boxes and walls are ignored. None: a
   :class:`PersonNotFoundError` naming the frame and what was found.
5. **Height** (:func:`estimate_height`): the vertical extent of the person
   from the floor (or, with no floor, from its lowest points) to the top of
   its points (robust percentiles), the largest over the first frames (a
   person may bend in some of them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import PointCloudError

__all__ = ["DEFAULT_MAX_POINTS", "UP_AXES", "Floor", "Person", "PersonNotFoundError", "voxel_downsample",
           "find_floor", "up_rotation", "find_people", "find_person", "estimate_height", "check_frame"]

#: default points a frame after input downsampling (about 1,000–2,000 keeps the
#: likelihood fast while leaving a few points per limb segment)
DEFAULT_MAX_POINTS = 1500
#: named up axes
UP_AXES = {"y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0), "-y": (0.0, -1.0, 0.0), "-z": (0.0, 0.0, -1.0)}
#: a person's size: vertical extent (m) and largest horizontal extent (m)
PERSON_HEIGHT = (0.8, 2.4)
PERSON_WIDTH = 2.6
#: fewest points of a cloud that could show a person
MIN_POINTS = 50
#: a cluster filling more of its face-on rectangle than this is a wall or a cabinet, not a person
MAX_FILL = 0.75
#: ... and has a top at least this wide against its middle (a person's head is narrower than the shoulders)
MAX_TOP = 0.7
#: ... and is this thin (m): the 5-95 % spread of its points across their main vertical plane. A wall's
#: points lie on a plane, spread only by the stereo noise; a body's seen surface curves round a torso and
#: limbs, thicker than this even with hanging arms, front-on or in profile (the measured spreads:
#: docs/strangers.md), and a person in profile fills its outline and has a head as deep as its chest, so
#: fill and top alone would call it a wall
MAX_WALL_THICKNESS = 0.10


class PersonNotFoundError(PointCloudError):
    """No cluster of a person's size in the cloud."""


def check_frame(points, where: str) -> np.ndarray:
    """A frame (K, 3) that can show a person: finite, at least :data:`MIN_POINTS` points, else a clear error."""
    P = np.asarray(points, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3:
        raise PointCloudError(f"{where}: points must have shape (K, 3), got {P.shape}")
    if len(P) == 0:
        raise PointCloudError(f"{where}: the frame is empty (no points); cannot find a person in it")
    bad = ~np.all(np.isfinite(P), axis=1)
    if bad.any():
        raise PointCloudError(f"{where}: {int(bad.sum())} point(s) are NaN or infinite (first at row "
                              f"{int(np.argmax(bad))}); drop them before tracking")
    if len(P) < MIN_POINTS:
        raise PointCloudError(f"{where}: {len(P)} points are too few to show a person (need at least {MIN_POINTS})")
    return P


# --------------------------------------------------------------------------- downsampling
#: the most cells (prod(dims)) of a grid whose occupied cells are stamped in a dense int32 table; a larger
#: grid (a vast extent against the cell size) is sorted instead (np.unique, the reference's way)
DENSE_CELLS = 1 << 22
#: ... and at most this many cells a point (a sparse grid's table costs more memory traffic than a sort)
DENSE_CELLS_PER_POINT = 64


def _cells_reference(P, h):
    """Each point's cell (N,) int64, 0..M-1 in ascending flat key, of the grid of cell size ``h`` (m)."""
    keys = np.floor((P - P.min(axis=0)) / h).astype(np.int64)
    dims = keys.max(axis=0) + 1
    flat = (keys[:, 0] * dims[1] + keys[:, 1]) * dims[2] + keys[:, 2]
    _, inv = np.unique(flat, return_inverse=True)
    return inv.reshape(-1)


def _centroids_reference(P, inv):
    """The centroids (M, 3) of the points (N, 3) of each cell of ``inv`` (N,) (:func:`_cells_reference`)."""
    n = inv.max() + 1
    cnt = np.bincount(inv, minlength=n)[:, None]
    return np.stack([np.bincount(inv, weights=P[:, j], minlength=n) for j in range(3)], axis=1) / cnt


def voxel_downsample_reference(points, max_points: int = DEFAULT_MAX_POINTS, voxel: float | None = None):
    """The plain reference of :func:`voxel_downsample` (the same arrays): every trial cell size sorted."""
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if _as_it_is(P, max_points, voxel):
        return P
    if voxel is None:
        ext = float(np.max(P.max(axis=0) - P.min(axis=0)))
        voxel = _cell_size(lambda h: _cells_reference(P, h).max() + 1, ext, max_points)
    return _centroids_reference(P, _cells_reference(P, voxel))


def _as_it_is(P, max_points, voxel) -> bool:
    """Whether the cloud ``P`` (N, 3) is downsampled to itself: at most ``max_points`` points (no ``voxel``), or
    none; a :class:`PointCloudError` for a size that is not positive."""
    if voxel is None:
        if int(max_points) < 1:
            raise PointCloudError(f"max_points must be a positive number of points, got {max_points}")
        return len(P) <= max_points
    if not voxel > 0:
        raise PointCloudError(f"voxel must be a positive size in metres, got {voxel}")
    return len(P) == 0


def _cell_size(count, ext: float, max_points: int):
    """The cell size (m) whose grid has about ``max_points`` occupied cells (``count(h)`` of them at size h):
    from the extent ``ext`` (m), corrected a few times by ``h ← h √(M / max_points)``; the size last counted,
    or one more step up when that one was still over."""
    h = max(ext, 1e-3) / np.sqrt(max_points)
    for _ in range(6):
        used = h
        m = count(h)
        if 0.8 * max_points <= m <= max_points:
            return used
        h *= np.sqrt(m / max_points) * (1.02 if m > max_points else 1.0)
    if m > max_points:  # still over: one more step up
        return h * np.sqrt(m / max_points) * 1.05
    return used


class _Grid:
    """One cloud's voxel grids at trial cell sizes: occupied-cell counts and centroids.

    The compiled dense-table kernels (:mod:`artrack.initialisation._voxel_numba`) where the grid has at
    most :data:`DENSE_CELLS` cells (and :data:`DENSE_CELLS_PER_POINT` a point) and the cloud is finite, the
    reference's sort otherwise; the same numbers either way. The kernels read the points as rows (3, N) (a
    copy, made once; so are the per-axis bounds, which numpy finds slowly across the short rows of (N, 3)).
    One int32 stamp table serves every trial (a new epoch each), grown when a trial's grid is larger.
    """

    def __init__(self, P):
        self.P = P
        self.X = np.ascontiguousarray(P.T)
        # the exact minima and maxima (NaN where a NaN is: then, or with infinities, the reference's way)
        self.lo, self.hi = self.X.min(axis=1), self.X.max(axis=1)
        self.finite = bool(np.isfinite(self.lo).all() and np.isfinite(self.hi).all())
        self.extent = [float(b - a) for a, b in zip(self.lo, self.hi)]  # each axis's (python floats: fast)
        self.limit = min(DENSE_CELLS, DENSE_CELLS_PER_POINT * max(len(P), 1))
        self.table, self.epoch = np.zeros(0, np.int32), 0
        self.keys, self.first = np.empty(len(P), np.int64), np.empty(len(P), np.int64)
        self.keys_h, self.keys_m = None, 0

    def _dims(self, h):
        """The grid's cells per axis ``(d0, d1, d2)`` at cell size ``h`` (float), or None: not dense."""
        if not self.finite:
            return None
        top = [math.floor(e / h) if 0 <= e / h < self.limit else -1 for e in self.extent]  # each axis's top key
        if min(top) < 0:
            return None
        d0, d1, d2 = (t + 1 for t in top)
        return (d0, d1, d2) if d0 * d1 * d2 <= self.limit else None

    def _stamp(self, h, dims):
        """The occupied cells' count at cell size ``h``, stamped with a new epoch; the points' keys kept."""
        from ._voxel_numba import occupied_cells  # numba loads on the first downsampling, not on import

        size = dims[0] * dims[1] * dims[2]
        if len(self.table) < size:
            self.table, self.epoch = np.zeros(size, np.int32), 0
        self.epoch += 1
        self.keys_h = h
        self.keys_m = occupied_cells(self.X, self.lo, h, dims[1], dims[2], self.table, self.epoch, self.keys,
                                     self.first)
        return self.keys_m

    def count(self, h):
        """The number of occupied cells (np.int64, as the reference's ``inv.max() + 1``) at cell size ``h``."""
        hf = float(h)
        dims = self._dims(hf)
        if dims is None:
            return _cells_reference(self.P, h).max() + 1
        return np.int64(self._stamp(hf, dims))

    def centroids(self, h):
        """The centroids (M, 3) of the occupied cells at cell size ``h``, in ascending flat key."""
        from ._voxel_numba import cell_centroids

        hf = float(h)
        dims = self._dims(hf)
        if dims is None:
            return _centroids_reference(self.P, _cells_reference(self.P, h))
        if self.keys_h != hf:
            self._stamp(hf, dims)
        return cell_centroids(self.X, self.keys, self.first, self.keys_m, self.table, self.epoch,
                              dims[0] * dims[1] * dims[2])


def _plain_size(voxel) -> bool:
    """Whether ``voxel`` divides float64 coordinates as its float64 value does (not a long double, say)."""
    return isinstance(voxel, (int, float, np.integer, np.float64, np.float32, np.float16))


def voxel_downsample(points, max_points: int = DEFAULT_MAX_POINTS, voxel: float | None = None) -> np.ndarray:
    """The centroids (M, 3) of the occupied cells of a voxel grid, M ≈ ``max_points`` (or cell size ``voxel``).

    Deterministic. A cloud of at most ``max_points`` points is returned as it is.
    The cell size starts from the cloud's extent and is corrected a few times
    by ``h ← h √(M / max_points)`` (a surface's cells scale as h⁻²); the result
    is within about 20 % of the target. The cells are counted and averaged by
    compiled kernels (:class:`_Grid`); the arrays are those of the plain
    :func:`voxel_downsample_reference`, bit for bit.
    """
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if _as_it_is(P, max_points, voxel):
        return P
    if voxel is None:
        grid = _Grid(P)
        return grid.centroids(_cell_size(grid.count, float(np.max(grid.hi - grid.lo)), max_points))
    if not _plain_size(voxel):
        return _centroids_reference(P, _cells_reference(P, voxel))
    return _Grid(P).centroids(voxel)


# --------------------------------------------------------------------------- floor and up axis
@dataclass(frozen=True)
class Floor:
    """The floor plane ``{x : normal · x = offset}`` (normal is up, unit), or None fields when not seen."""

    normal: np.ndarray
    offset: float
    inliers: int
    axis: str  # the named up axis nearest to the normal ("y", "z", "-y", "-z")


def _axis_name(n) -> str:
    i = int(np.argmax(np.abs(n)))
    name = "xyz"[i]
    return name if n[i] > 0 else "-" + name


def _ransac_plane(P, rng, iters=150, thr=0.03):
    best, best_n = None, None
    K = len(P)
    for _ in range(iters):
        a, b, c = P[rng.choice(K, 3, replace=False)]
        n = np.cross(b - a, c - a)
        nn = np.linalg.norm(n)
        if nn < 1e-9:
            continue
        n /= nn
        inl = np.abs(P @ n - n @ a) < thr
        if best is None or inl.sum() > best.sum():
            best, best_n = inl, n
    if best is None:
        return None
    # refine by least squares on the inliers
    Q = P[best]
    c = Q.mean(axis=0)
    n = np.linalg.svd(Q - c, full_matrices=False)[2][-1]
    if n @ best_n < 0:
        n = -n
    inl = np.abs(P @ n - n @ c) < thr
    return inl, n, float(n @ c)


def _stands_on(above, n) -> bool:
    """Whether one of the three largest clusters of ``above`` is upright on a plane of normal ``n``.

    What stands on a floor (a person) is elongated (the variance along its
    long axis at least twice that along the next) with that axis along the
    normal (within 45°); a person in front of a wall is not lying on the wall,
    and a box has no long axis.
    """
    if len(above) < MIN_POINTS:
        return False
    Q = voxel_downsample(above, voxel=0.05)
    labels = _components(Q, 0.12)
    for lab in np.argsort(-np.bincount(labels))[:3]:
        C = Q[labels == lab]
        if len(C) < MIN_POINTS // 2:
            break
        w, V = np.linalg.eigh(np.cov((C - C.mean(axis=0)).T))
        if w[-1] >= 2.0 * w[-2] and abs(float(V[:, -1] @ n)) >= np.cos(np.pi / 4):
            return True
    return False


def find_floor(points, rng: np.random.Generator, *, min_share: float = 0.10, max_tilt_deg: float = 25.0,
               planes: int = 3) -> Floor | None:
    """The floor plane of a cloud (K, 3), or None when none is seen (see the module docstring)."""
    P = voxel_downsample(points, 3000)
    if len(P) < MIN_POINTS:
        return None
    rest = P
    found = []
    cos_tilt = np.cos(np.deg2rad(max_tilt_deg))
    for _ in range(planes):
        if len(rest) < MIN_POINTS:
            break
        res = _ransac_plane(rest, rng)
        if res is None:
            break
        inl, n, d = res
        if inl.sum() < min_share * len(P):
            break
        off = P @ n - d
        others = off[np.abs(off) >= 0.08]  # clear of the plane's own noise (stereo: a few cm far away)
        if len(others) and np.mean(others < 0) > 0.5:
            n, d, off, others = -n, -d, -off, -others
        near_axis = max(abs(n[1]), abs(n[2])) >= cos_tilt
        one_side = len(others) == 0 or np.mean(others > 0) >= 0.9
        ext = float(np.percentile(others, 99.5)) if len(others) else 0.0
        upright = _stands_on(P[np.abs(off) >= 0.08], n)
        if near_axis and one_side and upright and ext >= PERSON_HEIGHT[0]:
            found.append((ext, int(inl.sum()), n, d))
        rest = rest[~inl]
    if not found:
        return None
    ext, count, n, d = max(found, key=lambda f: (f[0], f[1]))
    return Floor(normal=n, offset=d, inliers=count, axis=_axis_name(n))


def up_rotation(up) -> np.ndarray:
    """The rotation R (3, 3) with ``R @ up = +Y`` (the smallest such rotation; 180° about X for −Y)."""
    u = np.asarray(up, float)
    u = u / np.linalg.norm(u)
    y = np.array([0.0, 1.0, 0.0])
    c = float(u @ y)
    if c > 1 - 1e-12:
        return np.eye(3)
    if c < -1 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    v = np.cross(u, y)
    s = np.linalg.norm(v)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx * ((1 - c) / (s * s))


def principal_up(points) -> str:
    """"y" or "z": the coordinate axis nearest to the cloud's largest principal axis (a standing person's)."""
    P = np.asarray(points, float)
    w, V = np.linalg.eigh(np.cov((P - P.mean(axis=0)).T))
    a = V[:, -1]
    return "y" if abs(a[1]) >= abs(a[2]) else "z"


# --------------------------------------------------------------------------- the person's cluster
def _components(P, link):
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    pairs = cKDTree(P).query_pairs(link, output_type="ndarray")
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(P), len(P)))
    return connected_components(g, directed=False)[1]


def _fill(Q, cell=None):
    """How much of its bounding rectangle a cluster fills seen face-on, and how narrow its top is.

    The points are projected onto the vertical plane of their main horizontal
    direction and binned in ``cell`` squares (default 2.5 × the median spacing
    of the projected points, at least 5 cm); the share of the occupied squares
    in the rectangle between the 1st and 99th percentiles is returned. A piece
    of wall or a cabinet fills its rectangle (≈ 0.9); a person does not (the
    head is narrower than the shoulders, the legs have a gap, the arms stick
    out: ≈ 0.3–0.6), whatever the sensor noise — except a person whose arms
    hang at the sides; then the top (a head) is much narrower than the middle
    (shoulders and arms), which is the second number returned: the width of
    the top 15 % over the width at 40–70 % of the height (a wall: ≈ 1).
    """
    if len(Q) < 3:
        return 1.0, 1.0
    xz = Q[:, [0, 2]] - Q[:, [0, 2]].mean(axis=0)
    a = np.linalg.eigh(np.cov(xz.T))[1][:, 1]  # the main horizontal direction
    uv = np.stack([xz @ a, Q[:, 1]], axis=1)
    if cell is None:  # a few times the points' spacing in that view, so that sparse clouds fill too
        from scipy.spatial import cKDTree

        spacing = float(np.median(cKDTree(uv).query(uv, k=2)[0][:, 1]))
        cell = max(0.05, 2.5 * spacing)
    lo, hi = np.percentile(uv, 1, axis=0), np.percentile(uv, 99, axis=0)
    inside = np.all((uv >= lo) & (uv <= hi), axis=1)
    shape = np.maximum(np.ceil((hi - lo) / cell).astype(int), 1)
    ij = np.minimum(((uv[inside] - lo) / cell).astype(int), shape - 1)
    fill = float(len(np.unique(ij[:, 0] * shape[1] + ij[:, 1])) / (shape[0] * shape[1]))
    # the width of the top 15 % against the width at 40–70 % of the height (a head against shoulders)
    h = hi[1] - lo[1]
    top = uv[uv[:, 1] >= hi[1] - 0.15 * h, 0]
    mid = uv[(uv[:, 1] >= lo[1] + 0.4 * h) & (uv[:, 1] <= lo[1] + 0.7 * h), 0]
    if len(top) < 3 or len(mid) < 3:
        return fill, 1.0
    wt = np.percentile(top, 95) - np.percentile(top, 5)
    wm = np.percentile(mid, 95) - np.percentile(mid, 5)
    return fill, float(wt / max(wm, 1e-6))


def _thickness(Q) -> float:
    """The 5-95 % spread (m) of a cluster's points across its main vertical plane (a wall: its noise)."""
    if len(Q) < 3:
        return 0.0
    xz = Q[:, [0, 2]] - Q[:, [0, 2]].mean(axis=0)
    normal = np.linalg.eigh(np.cov(xz.T))[1][:, 0]  # the horizontal direction of least spread
    d = xz @ normal
    return float(np.percentile(d, 95) - np.percentile(d, 5))


@dataclass(frozen=True, eq=False)
class Person:
    """One person-sized cluster of a frame (canonical frame, +Y up).

    points : (M, 3) — its full-resolution points, metres
    centroid : (3,) — the mean of its points, metres
    height_m : float — floor (or its lowest points) to the top of its points, metres
    count : int — its cells in the 3 cm voxel grid the clusters are found on (its size)
    """

    points: np.ndarray
    centroid: np.ndarray
    height_m: float
    count: int


def find_people(points, floor_height: float | None, where: str = "the cloud", *, link: float = 0.10):
    """Every person-sized cluster of a cloud (canonical frame, Y up), largest first, and every cluster judged.

    Returns ``(people, judged)``: a list of :class:`Person` (possibly empty) and the JSON-ready description of
    each cluster looked at (see the module docstring, step 4); raises :class:`PersonNotFoundError` only when
    fewer than :data:`MIN_POINTS` points are above the floor.
    """
    from scipy.spatial import cKDTree

    P = np.asarray(points, float)
    if floor_height is not None:
        P = P[P[:, 1] > floor_height + 0.02]
    if len(P) < MIN_POINTS:
        raise PersonNotFoundError(f"{where}: only {len(P)} points above the floor; no person to track")
    Q = voxel_downsample(P, voxel=0.03)
    labels = _components(Q, link)
    counts = np.bincount(labels)
    judged, people = [], []
    for lab in np.argsort(-counts):
        if counts[lab] < MIN_POINTS // 2:
            break
        C = Q[labels == lab]
        lo = floor_height if floor_height is not None else float(np.percentile(C[:, 1], 0.5))
        height = float(np.percentile(C[:, 1], 99.5)) - lo
        width = float(np.max(np.ptp(C[:, [0, 2]], axis=0)))
        fill, top = _fill(C)
        thickness = _thickness(C)
        wall = fill >= MAX_FILL and top >= MAX_TOP and thickness <= MAX_WALL_THICKNESS
        ok = PERSON_HEIGHT[0] <= height <= PERSON_HEIGHT[1] and width <= PERSON_WIDTH and not wall
        judged.append({"points": int(counts[lab]), "height_m": round(height, 3), "width_m": round(width, 3),
                       "fill": round(fill, 3), "top_width_ratio": round(top, 3),
                       "thickness_m": round(thickness, 3), "person": bool(ok)})
        if ok:
            # the full-resolution points of the cluster: those within 5 cm of its cells
            d, _ = cKDTree(C).query(P, distance_upper_bound=0.05)
            M = P[np.isfinite(d)]
            people.append(Person(points=M, centroid=M.mean(axis=0), height_m=height, count=int(counts[lab])))
    return people, judged


def _not_found(where: str, judged) -> PersonNotFoundError:
    desc = "; ".join(f"{j['points']} pts, {j['height_m']:.2f} m tall, {j['width_m']:.2f} m wide, "
                     f"fills {100 * j['fill']:.0f}% of its outline, top/middle width {j['top_width_ratio']:.2f}, "
                     f"{100 * j['thickness_m']:.0f} cm thick" for j in judged[:4]) or "none"
    return PersonNotFoundError(
        f"{where}: no cluster of a person's size ({PERSON_HEIGHT[0]}–{PERSON_HEIGHT[1]} m tall, at most "
        f"{PERSON_WIDTH} m across, not a filled rectangle like a wall); largest clusters: {desc}")


def find_person(points, floor_height: float | None, where: str = "the cloud", *, link: float = 0.10):
    """The largest person's points (canonical frame, Y up) and a description of every cluster judged.

    Returns ``(points (M, 3), info)``; raises :class:`PersonNotFoundError` when
    no cluster has a person's size (see the module docstring). Every person of
    the cloud: :func:`find_people`; one of them by a rule: :mod:`artrack.initialisation.people`.
    """
    people, judged = find_people(points, floor_height, where, link=link)
    if not people:
        raise _not_found(where, judged)
    return people[0].points, {"clusters": judged}


def estimate_height(person_frames, floor_height: float | None) -> float:
    """The person's height (m): floor (or lowest points) to the top of the points, the largest over frames."""
    best = 0.0
    for C in person_frames:
        lo = floor_height if floor_height is not None else float(np.percentile(C[:, 1], 0.3))
        best = max(best, float(np.percentile(C[:, 1], 99.7)) - lo)
    return best
