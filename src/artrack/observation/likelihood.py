"""The half-cylinder skin likelihood p(Z | θ) (paper Sec. 4).

A pose is judged by how close the recorded points lie to the skin it predicts:

    log p(Z | θ) = Σ_k −min(D(θ, z_k), τ)² / (2σ²)        (up to a constant)

with ``D`` the distance from point ``z_k`` to the skin and ``τ`` a threshold that
caps what any one point (an outlier, a stray background pixel) can cost.

Geometry of the skin
--------------------
Every bone ``b`` is a segment from ``a`` (its parent point) to ``e`` (its child
point), of length ``L = |e − a| > 0``, axis ``u = (e − a) / L`` and skin radius
``r_b``. Around it lies a cylinder of radius ``r_b`` closed at both ends by flat
disks. A stereo camera at centre ``c`` sees only the half of it that faces the
camera, so the skin of a bone is that half:

* **Which half.** Let ``v`` be the unit component of ``c − a`` perpendicular to
  the axis (it is the same for every point of the axis). A point of the bone's
  surface is *visible* when its offset from the axis has ``· v ≥ 0``. The skin
  of the bone is the half-shell ``{a + s u + w : s ∈ [0, L], w ⟂ u, |w| = r_b,
  w · v ≥ 0}`` together with the two half-disks that close it at
  ``s = 0`` and ``s = L`` (``w`` of length ≤ r_b, ``w · v ≥ 0``). The flat cut
  through the axis is *not* skin (it is inside the body). This is the paper's
  orthographic "half facing the camera"; a perspective camera sees slightly
  less than a half, which the threshold τ absorbs.
* **Coordinates of a point.** For a point ``z`` let ``s = (z − a) · u`` (along
  the axis), ``q = (z − a) − s u`` (across it), ``ρ = |q|``, ``x = q · v``
  (towards the camera) and ``y = √(ρ² − x²)`` (sideways, unsigned).
  ``e_ax = max(−s, s − L, 0)`` is how far the point lies beyond an end and
  ``d_cap = |min(s, L − s)|`` its axial distance to the nearer end plane.
* **Distance.** ``D² = min(curved², caps²)`` where

  - camera side (``x ≥ 0``): ``curved² = e_ax² + (ρ − r)²`` and
    ``caps² = d_cap² + max(ρ − r, 0)²``;
  - hidden side (``x < 0``): the nearest points of the half-shell are on its two
    silhouette lines ``(x, y) = (0, ±r)``: ``curved² = e_ax² + x² + (y − r)²``
    and ``caps² = d_cap² + x² + max(y − r, 0)²``.

  Consequences (tested on hand-computed cases): a point *inside* the cylinder
  on the camera side is ``min(r − ρ, s, L − s)`` from the skin (the wall or an
  end disk, whichever is nearer); a point *beyond an end* within the radius is
  ``s − L`` (or ``−s``) away, the end disk; beyond an end and outside the
  radius it is the distance to the rim; a point on the *hidden side* outside
  the cylinder is the distance to the nearer silhouette line, so a point behind
  a limb is *not* explained by that limb.
* **Union.** The skin is the union over bones, so ``D = min_b D_b``.
* **Degenerate cases.** A bone of length < 1e-12 m carries no skin (its
  ``D_b = ∞``). When the camera centre lies on a bone's axis line (``|v| <
  1e-12``) every direction counts as facing the camera.

The full-cylinder skin
----------------------
A cloud fused from several calibrated cameras (or any cloud whose viewpoint
is unknown) sees every side of a limb, so no half is hidden. With
``skin="full"`` the skin of a bone is the whole closed cylinder (curved wall
and both end disks): ``D² = min(e_ax² + (ρ − r)², d_cap² + max(ρ − r, 0)²)``
for every point — the camera-side formula applied everywhere, i.e. the
half-cylinder with ``v = 0``. The camera centre is then ignored.

Two implementations compute the same numbers: a plain NumPy reference
(``backend="numpy"``, loops over bones, broadcasts over particles × points) and a
compiled Numba kernel (``backend="numba"``, vectorised over particles, see
:mod:`artrack.observation._likelihood_numba`) that skips point–bone pairs that cannot be
nearer than τ: every particle's bone lies within δ of the particles' mean
bone, so a point farther than ``r_b + τ + δ`` from the mean bone cannot lower
its capped term through that bone. The pruning is exact.

The head above the head point
-----------------------------
A recording's "head" joint is not the top of the head: Bandai's sits at the
skull's base (its end site has zero length), CMU's a head's height below its
end site. The skin of the neck -> head bone stops at that point, so the points
of the skull above it are explained only by a model lifted towards them: the
likelihood of the true pose, shifted vertically, peaks above it, and the
tracker's whole body floats high (docs/tracker-defaults.md, "The head above
the head point").
``head_extension`` (m) prolongs the skin of that bone beyond the head point
along the bone; :func:`measure_head_extension` measures it per person from a
cloud at a known pose (the crown's height above the head point). The default,
0, is the paper's skin.

Depth noise along the ray
-------------------------
A stereo (or structured-light) camera measures a point's depth along its
pixel's ray, and the error of that depth grows as its square: σ_z = κ z²
(κ = σ_d / (f B) for stereo, :attr:`artrack.simulation.sensor.StereoCamera.depth_noise`).
Across the ray the error is a fraction of a pixel. At 3 m the default camera's
σ_z is ~1.4 cm, below the filter's σ; on the shared 8 m walk filmed from the
side it is 11-14 cm, larger than every limb's radius, and the paper's
Euclidean distance is then biased: a point scattered behind a limb's axis is
explained by the limb's silhouette line (``√(x² + r²)``), more cheaply than one
scattered as far in front (``|x − r|``), so the likelihood's peak moves the
limb, and the whole walker, towards the camera (docs/tracker-defaults.md,
"The depth noise along the rays", has the measured shifts).

``depth_noise = κ > 0`` models the measurement instead: the noise of point
``k`` is ``σ² I + σ_ray,k² w_k w_kᵀ``, with ``w_k`` its unit ray from the camera
centre, ``σ_ray,k = κ R_k²`` (``R_k`` its range: the depth along the optical
axis is not known to the likelihood; the two differ by the cosine of the
angle off the axis, ≤ 15 % in a 64° field of view) and ``g_k = σ_ray,k² / σ²``.
Every skin piece's squared distance is then measured in σ's metres under that
noise (M = I − β w wᵀ, β = g / (1 + g)):

* **where the point's ray enters the bone's cylinder wall** (at axial position
  in [0, L]), the point was measured there: its depth residual Δ along the
  ray gives ``Δ² / (1 + g)``, on either side of the axis; on the camera side
  the tangent-plane term below may be smaller and is kept, the hidden side's
  silhouettes are not used for such a point;
* **otherwise**, on the camera side, the wall and end disks: the distance to
  the tangent plane at the nearest skin point, ``D⁴ / (D² + g (r·w)²)``, with
  ``r`` the residual to that point (of length D);
* on the hidden side, the wall is its two silhouette lines: the exact
  distance under M to the nearer segment ``o + σ u``, ``σ ∈ [0, L]``; the end
  disks as on the camera side.

Every term is at least the Euclidean one over ``1 + g`` (the entry point and
the silhouette lie on the skin), so the kernel's pruning stays exact with the
reach ``τ √(1 + g_k)``. The limb above then peaks at the truth, and the
walker's peak moves part of the way back (the rest is the union of bones: a
point scattered behind the near arm is explained by the torso behind it). 0,
the default, is the paper's distance (and the paper's protocol uses it); κ > 0 needs the
half skin (a fused cloud has no single ray per point).

Units: metres. Shapes: ``starts``, ``ends`` (N, B, 3); ``radii`` (B,);
``points`` (K, 3); the result (N,) float64. An empty cloud (K = 0) carries no
evidence: every particle gets log-likelihood 0.
"""

from __future__ import annotations

import numpy as np

from ..core.kinematics import forward_kinematics
from ..core.skeleton import Skeleton
from ..errors import ArgumentError
from .threads import threads_for, using_threads
from .head import (MAX_HEAD_EXTENSION, check_extension, check_number, head_bones, measure_head_extension,
                   skin_segments)

__all__ = [
    "DEFAULT_SIGMA",
    "DEFAULT_TAU",
    "HalfCylinderLikelihood",
    "check_depth_noise",
    "ray_gains",
    "unit_rays",
    "SKINS",
    "FIT_NEAR",
    "FIT_LOST_SHARE",
    "LostTrackWarning",
    "head_bones",
    "measure_head_extension",
    "MAX_HEAD_EXTENSION",
    "skin_fit",
    "skin_segments",
    "log_likelihood_segments",
    "skin_distance_squared",
]

#: Default noise scale σ (m): stereo depth noise of the default camera at 3 m
#: (~1.5–3 cm) plus the mismatch between the true body and the cylinder skin.
#: (The particle filter of :mod:`artrack.tracking.run` tempers this: see
#: ``TrackConfig``.)
DEFAULT_SIGMA = 0.03
#: Default threshold τ (m): beyond ~3σ a point is treated as an outlier.
DEFAULT_TAU = 0.10

_EPS = 1e-12
#: a ray within ~1e-6 rad of a bone's axis has no defined entry into its wall
_RAY_EPS = 1e-6

#: the skins: "half" (one camera sees the half of every limb facing it, the
#: paper's) and "full" (the closed cylinder: fused multi-camera clouds)
SKINS = ("half", "full")


#: the fit measure: a point is explained when it lies within FIT_NEAR (m) of the
#: skin; a frame where fewer than FIT_LOST_SHARE of the points are is lost
FIT_NEAR = 0.03
FIT_LOST_SHARE = 0.2


class LostTrackWarning(RuntimeWarning):
    """The model explains almost none of a frame's points."""


def _check_skin(skin):
    if skin not in SKINS:
        raise ArgumentError(f"skin must be one of {', '.join(SKINS)}, got {skin!r}")


# --------------------------------------------------------------------------- validation
def _check_inputs(starts, ends, radii, points, camera_centre, sigma, tau):
    starts = np.asarray(starts, dtype=np.float64)
    ends = np.asarray(ends, dtype=np.float64)
    if starts.ndim != 3 or starts.shape[2] != 3:
        raise ArgumentError(f"starts must have shape (N, B, 3), got {starts.shape}")
    if ends.shape != starts.shape:
        raise ArgumentError(f"ends must have the shape of starts {starts.shape}, got {ends.shape}")
    B = starts.shape[1]
    radii = np.asarray(radii, dtype=np.float64).reshape(-1)
    if radii.shape != (B,):
        raise ArgumentError(f"radii must have shape ({B},) (one per bone), got {radii.shape}")
    if not (np.isfinite(radii).all() and (radii >= 0).all()):  # (the array methods: cheaper than np.all)
        raise ArgumentError("radii must be finite and non-negative")
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ArgumentError(f"points must have shape (K, 3), got {points.shape}")
    if not np.isfinite(points).all():
        raise ArgumentError("points contain non-finite values (drop NaN points before weighing)")
    if not (np.isfinite(starts).all() and np.isfinite(ends).all()):
        raise ArgumentError("bone end points contain non-finite values")
    c = np.asarray(camera_centre, dtype=np.float64).reshape(-1)
    if c.shape != (3,) or not np.isfinite(c).all():
        raise ArgumentError(f"camera_centre must be 3 finite numbers, got {camera_centre!r}")
    # σ = 1e-300 squares to 0: the kernel's 1/(2σ²) would divide by zero
    if not (np.isfinite(sigma) and sigma > 0 and float(sigma) ** 2 > 0 and np.isfinite(0.5 / float(sigma) ** 2)):
        raise ArgumentError(f"sigma must be a positive number of metres whose square is a normal float, got {sigma}")
    if not (np.isfinite(tau) and tau > 0):
        raise ArgumentError(f"tau must be a positive number of metres, got {tau}")
    return starts, ends, radii, points, c


# --------------------------------------------------------------------------- reference
def skin_distance_squared(starts, ends, radii, points, camera_centre, skin: str = "half",
                          ray_gain=None) -> np.ndarray:
    """Squared distance D² from every point to the half- (or full-) cylinder skin (NumPy reference).

    Parameters
    ----------
    starts, ends : (N, B, 3) bone end points, metres
    radii : (B,) skin radius per bone, metres
    points : (K, 3) metres
    camera_centre : (3,) metres (ignored by the full skin)
    skin : "half" (default) or "full"
    ray_gain : (K,) or None — per point, the depth noise's variance along its camera ray over σ²
        (:func:`ray_gains`); then every skin piece's D² is weighed by it (``D⁴ / (D² + g (r·w)²)``, see
        "Depth noise along the ray" in the module docstring). None: the paper's Euclidean distance.

    Returns
    -------
    (N, K) float64, m² (``inf`` where every bone is degenerate).
    """
    _check_skin(skin)
    starts = np.asarray(starts, dtype=np.float64)
    ends = np.asarray(ends, dtype=np.float64)
    points = np.asarray(points, dtype=np.float64)
    c = np.asarray(camera_centre, dtype=np.float64)
    N, B, _ = starts.shape
    best = np.full((N, points.shape[0]), np.inf)
    if ray_gain is not None:
        gain = np.asarray(ray_gain, dtype=np.float64).reshape(-1)
        w = unit_rays(points, c)
    for b in range(B):
        a = starts[:, b]                                   # (N, 3)
        axis = ends[:, b] - a
        L = np.linalg.norm(axis, axis=1)                   # (N,)
        ok = L >= _EPS
        u = np.where(ok[:, None], axis / np.where(ok, L, 1.0)[:, None], 0.0)
        ca = c - a
        vp = ca - np.sum(ca * u, axis=1)[:, None] * u
        vn = np.linalg.norm(vp, axis=1)
        all_visible = (vn < _EPS) | (skin == "full")
        v = vp / np.where(all_visible, 1.0, vn)[:, None]
        r = radii[b]
        d = points[None, :, :] - a[:, None, :]             # (N, K, 3)
        s = np.einsum("nkj,nj->nk", d, u)
        q2 = np.maximum(np.einsum("nkj,nkj->nk", d, d) - s * s, 0.0)
        rho = np.sqrt(q2)
        x = np.einsum("nkj,nj->nk", d, v)
        Ln = L[:, None]
        e_ax = np.maximum(np.maximum(-s, s - Ln), 0.0)
        d_cap = np.abs(np.minimum(s, Ln - s))
        front = (x >= 0) | all_visible[:, None]
        y = np.sqrt(np.maximum(q2 - x * x, 0.0))
        curved_front = e_ax ** 2 + (rho - r) ** 2
        caps_front = d_cap ** 2 + np.maximum(rho - r, 0.0) ** 2
        curved_back = e_ax ** 2 + x * x + (y - r) ** 2
        caps_back = d_cap ** 2 + x * x + np.maximum(y - r, 0.0) ** 2
        if ray_gain is None:
            d2 = np.where(front, np.minimum(curved_front, caps_front), np.minimum(curved_back, caps_back))
        else:
            # the residual r = z − (nearest point of the piece), dotted with the point's ray w: an axial part
            # along u, the part along v behind the axis (hidden side), and a radial part along the unit
            # direction of q − x_n v (0 where that is 0: an on-axis point has no defined direction)
            xn = np.where(front, 0.0, x)
            side = np.where(front, rho, y)                  # |q − x_n v|
            radial = side - r
            s_near = np.clip(s, 0.0, Ln)                    # the wall's nearest axial position
            s_end = np.where(s < 0.5 * Ln, 0.0, Ln)         # the nearer end disk
            uw = np.einsum("kj,nj->nk", w, u)
            vw = np.einsum("kj,nj->nk", w, v)
            dw = np.einsum("nkj,kj->nk", d, w)
            qw = dw - s * uw
            pw = np.where(side > _EPS, (qw - xn * vw) / np.where(side > _EPS, side, 1.0), 0.0)
            rw_wall = (s - s_near) * uw + xn * vw + radial * pw
            rw_cap = (s - s_end) * uw + xn * vw + np.maximum(radial, 0.0) * pw
            wall = np.where(front, curved_front, curved_back)
            cap = np.where(front, caps_front, caps_back)
            # the hidden side's wall is the two silhouette lines: the exact distance, in the noise's metric
            # M = I − β w wᵀ (β = g / (1 + g)), from the point to the nearer one, o + σ u with σ ∈ [0, L]
            beta = gain / (1.0 + gain)
            ysafe = np.where(y > _EPS, y, 1.0)
            ow = np.where(y > _EPS, r * (qw - x * vw) / ysafe, 0.0)       # o·w, o = ±r t̂ (the nearer line)
            e0w = dw - ow
            e0e0 = s * s + x * x + (y - r) ** 2
            uMu = 1.0 - beta * uw * uw
            uMe = s - beta * uw * e0w
            sig_ = np.clip(uMe / uMu, 0.0, Ln)
            line = np.maximum(e0e0 - beta * e0w * e0w - 2.0 * sig_ * uMe + sig_ * sig_ * uMu, 0.0)
            wall_w = np.where(front, _ray_weighted(wall, rw_wall, gain), line)
            d2 = np.minimum(wall_w, _ray_weighted(cap, rw_cap, gain))
            # the point slid along its ray to where that ray first enters the cylinder's wall: in the plane
            # across the axis the ray's direction is w − (u·w) u, of length m; the point lies `along` it from
            # the ray's nearest approach to the axis, at `lat` from the axis
            m = np.sqrt(np.maximum(1.0 - uw * uw, 0.0))
            ok_m = m > _RAY_EPS
            m_safe = np.where(ok_m, m, 1.0)
            along = qw / m_safe
            lat2 = q2 - along * along
            chord = np.sqrt(np.maximum(r * r - lat2, 0.0))
            delta = (along + chord) / m_safe                     # behind the entry point, along the ray (m)
            s_hit = s - delta * uw
            hit = ok_m & (lat2 <= r * r) & (s_hit >= 0.0) & (s_hit <= Ln)
            # a point whose ray enters the wall was measured there: its depth residual explains it (and, on the
            # camera side, its distance to the skin's tangent plane); the hidden side's silhouettes do not
            d2 = np.where(hit, np.minimum(np.where(front, d2, np.inf), delta * delta / (1.0 + gain)), d2)
        d2 = np.where(ok[:, None], d2, np.inf)
        np.minimum(best, d2, out=best)
    return best


def _ray_weighted(d2, rw, gain):
    """``D⁴ / (D² + g (r·w)²)``: the squared distance, in σ's metres, from a point to the tangent plane at its
    nearest skin point under noise σ² I + g σ² w wᵀ (0 on the skin)."""
    den = d2 + gain * rw * rw
    return np.where(den > 0, d2 * d2 / np.where(den > 0, den, 1.0), 0.0)


def unit_rays(points, camera_centre) -> np.ndarray:
    """(K, 3) every point's unit ray from ``camera_centre`` (0 for a point at the centre)."""
    w = np.asarray(points, dtype=np.float64).reshape(-1, 3) - np.asarray(camera_centre, dtype=np.float64)
    return w / np.maximum(np.linalg.norm(w, axis=1, keepdims=True), _EPS)


def ray_gains(points, camera_centre, depth_noise: float, sigma: float) -> np.ndarray:
    """(K,) per point, ``(κ R²)² / σ²``: the variance of its depth noise along its ray (κ = ``depth_noise``,
    1/m; R its range from ``camera_centre``, m) over the likelihood's σ² (m)."""
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    R2 = np.sum((P - np.asarray(camera_centre, dtype=np.float64)) ** 2, axis=1)
    return (float(depth_noise) * R2) ** 2 / float(sigma) ** 2


def _reference(starts, ends, radii, points, c, sigma, tau, skin="half", gain=None):
    d2 = skin_distance_squared(starts, ends, radii, points, c, skin, gain)
    return -np.sum(np.minimum(d2, tau * tau), axis=1) / (2.0 * sigma * sigma)


# --------------------------------------------------------------------------- functional core
def log_likelihood_segments(starts, ends, radii, points, camera_centre, sigma: float = DEFAULT_SIGMA,
                            tau: float = DEFAULT_TAU, backend: str = "numba", skin: str = "half",
                            depth_noise: float = 0.0, precision: str = "double") -> np.ndarray:
    """log p(Z | θ) of N skins given as bone segments.

    Parameters
    ----------
    starts, ends : (N, B, 3) bone end points (parent point, child point), metres
    radii : (B,) skin radius per bone, metres
    points : (K, 3) observed points, metres, all finite
    camera_centre : (3,) camera centre in world coordinates, metres
    sigma, tau : noise scale and distance threshold, metres
    backend : "numba" (default, pruned parallel kernel) or "numpy" (reference)
    skin : "half" (default, the paper's) or "full" (closed cylinders; the camera centre is ignored)
    depth_noise : κ (1/m), the camera's depth noise σ_z = κ R² at range R; > 0 weighs every point's residual
        along its ray by it ("Depth noise along the ray" above; the half skin only). 0: the paper's distance.
    precision : "double" (default) or "single": the compiled kernel's distances in float32 (the sums stay
        float64; about 1e-5 nats from the double kernel; :mod:`._likelihood_numba`). The reference is double.

    Returns
    -------
    (N,) float64 log-likelihoods ``Σ_k −min(D, τ)² / (2σ²)``; zeros when K = 0.
    """
    _check_skin(skin)
    _check_precision(precision, backend)
    if camera_centre is None and skin == "full":
        camera_centre = np.zeros(3)
    depth_noise = check_depth_noise(depth_noise, skin)
    starts, ends, radii, points, c = _check_inputs(starts, ends, radii, points, camera_centre, sigma, tau)
    N = starts.shape[0]
    if points.shape[0] == 0 or N == 0:
        return np.zeros(N)
    gain = ray_gains(points, c, depth_noise, sigma) if depth_noise > 0 else None
    if backend == "numpy":
        return _reference(starts, ends, radii, points, c, float(sigma), float(tau), skin, gain)
    if backend == "numba":
        from ._likelihood_numba import log_likelihood_pruned
        rays = None if gain is None else unit_rays(points, c)
        return log_likelihood_pruned(starts, ends, radii, points, c, float(sigma), float(tau), full=skin == "full",
                                     gain=gain, rays=rays, single_precision=precision == "single")
    raise ArgumentError(f"backend must be 'numba' or 'numpy', got {backend!r}")


#: the compiled kernel's precisions (:func:`log_likelihood_segments`)
PRECISIONS = ("double", "single")


def _check_precision(precision, backend) -> None:
    if precision not in PRECISIONS:
        raise ArgumentError(f"precision must be one of {', '.join(PRECISIONS)}, got {precision!r}")
    if precision == "single" and backend != "numba":
        raise ArgumentError("precision='single' is the compiled kernel's (backend='numba'); the numpy reference "
                            "is double")


def check_depth_noise(depth_noise, skin: str = "half") -> float:
    """``depth_noise`` (κ, 1/m) as a float, or a TypeError / ArgumentError naming what is wrong with it (a
    number >= 0; > 0 needs the half skin)."""
    depth_noise = check_number(depth_noise, "depth_noise", "1/m")
    if depth_noise > 0 and skin != "half":
        raise ArgumentError("depth_noise weighs a point along its ray to one camera: it needs the half skin "
                            "(a fused cloud's rays are unknown)")
    return depth_noise


# --------------------------------------------------------------------------- skeleton front-end
class HalfCylinderLikelihood:
    """The Sec. 4 likelihood of a skeleton seen by a camera at ``camera_centre``.

    Parameters
    ----------
    skeleton : Skeleton
        Its ``bones`` give the segments; its ``radii`` the default skin radii
        (anthropometric proportions of the bone lengths,
        :func:`artrack.core.skeleton.anthropometric_radii`).
    camera_centre : (3,) metres, world coordinates
    sigma, tau : metres (defaults :data:`DEFAULT_SIGMA`, :data:`DEFAULT_TAU`)
    radii : (B,) metres, optional — overrides ``skeleton.radii``
    backend : "numba" or "numpy"
    skin : "half" (default) or "full" — the closed cylinders of a fused
        multi-camera cloud; then ``camera_centre`` may be None (it is ignored)
    head_extension : metres the head bone's skin reaches beyond the head point (0: the paper's skin; see
        :func:`measure_head_extension`)
    precision : "double" (default) or "single" (the compiled kernel's distances in float32:
        :func:`log_likelihood_segments`)
    """

    def __init__(self, skeleton: Skeleton, camera_centre, sigma: float = DEFAULT_SIGMA,
                 tau: float = DEFAULT_TAU, radii=None, backend: str = "numba", skin: str = "half",
                 head_extension: float = 0.0, depth_noise: float = 0.0, precision: str = "double"):
        if not isinstance(skeleton, Skeleton):
            raise TypeError(f"expected a Skeleton, got {type(skeleton).__name__}")
        if backend not in ("numba", "numpy"):
            raise ArgumentError(f"backend must be 'numba' or 'numpy', got {backend!r}")
        _check_skin(skin)
        _check_precision(precision, backend)
        self.skin = skin
        self.precision = precision
        if camera_centre is None:
            if skin != "full":
                raise ArgumentError("the half-cylinder skin needs the camera centre (or use skin='full')")
            camera_centre = np.zeros(3)
        self.skeleton = skeleton
        self.camera_centre = np.asarray(camera_centre, dtype=np.float64).reshape(-1)
        self.sigma = float(sigma)
        self.tau = float(tau)
        self.radii = np.asarray(skeleton.radii if radii is None else radii, dtype=np.float64).reshape(-1)
        self.backend = backend
        self.head_extension = check_extension(head_extension)
        self.depth_noise = check_depth_noise(depth_noise, skin)
        if skeleton.n_bones == 0:
            raise ArgumentError(f"skeleton {skeleton.name!r} has no bones to carry a skin")
        # Validate once so a bad parameter fails at construction, not mid-filter.
        _check_inputs(np.zeros((1, skeleton.n_bones, 3)), np.zeros((1, skeleton.n_bones, 3)), self.radii,
                      np.zeros((0, 3)), self.camera_centre, self.sigma, self.tau)

    def __repr__(self):
        return (f"HalfCylinderLikelihood({self.skeleton.name!r}, camera_centre={self.camera_centre.tolist()}, "
                f"sigma={self.sigma}, tau={self.tau}, backend={self.backend!r}, skin={self.skin!r}, "
                f"head_extension={self.head_extension}, depth_noise={self.depth_noise}, precision={getattr(self, 'precision', 'double')!r})")

    def segments(self, positions):
        """Skin segment starts and ends (N, B, 3) from point positions (N, J, 3) (:func:`skin_segments`)."""
        return skin_segments(self.skeleton, positions, self.head_extension)

    def log_likelihood_positions(self, positions, points) -> np.ndarray:
        """(N,) log-likelihoods from positions (N, J, 3) already computed, metres."""
        a, e = self.segments(positions)
        return log_likelihood_segments(a, e, self.radii, points, self.camera_centre, self.sigma, self.tau,
                                       backend=self.backend, skin=self.skin, depth_noise=self.depth_noise,
                                       precision=getattr(self, "precision", "double"))  # (older pickles)

    def log_likelihood(self, theta, points) -> np.ndarray:
        """(N,) log-likelihoods of poses ``theta`` (N, D) (or (D,) -> (1,)) given points (K, 3)."""
        arr, _ = self.skeleton.check_theta(theta)
        with using_threads(threads_for(len(arr) * len(np.asarray(points).reshape(-1, 3)))):  # .threads
            pos = forward_kinematics(self.skeleton, arr, backend=self.backend)
        return self.log_likelihood_positions(pos, points)

    __call__ = log_likelihood


def skin_fit(skeleton: Skeleton, positions, clouds, camera_centre=None, skin: str = "half",
             near: float = FIT_NEAR, head_extension: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A ground-truth-free fit measure of a track: per frame, how much of the cloud the skin explains.

    Parameters
    ----------
    skeleton : Skeleton (bones, radii)
    positions : (T, J, 3) the estimate's points, metres
    clouds : T clouds (K_t, 3), metres
    camera_centre : (3,) metres (the half skin's camera), or None for the full skin
    near : metres
    head_extension : metres, the tracker's (:class:`HalfCylinderLikelihood`)

    Returns
    -------
    ``(share (T,), distance (T,))``: the share of points within ``near`` of the
    skin and the mean point-to-skin distance (m); NaN for an empty frame. A
    track that has lost the person has a share near 0, however equal (and so
    high) the particles' effective sample size.
    """
    pos = np.asarray(positions, dtype=np.float64)
    c = np.zeros(3) if camera_centre is None else camera_centre
    share = np.full(len(pos), np.nan)
    dist = np.full(len(pos), np.nan)
    for t, P in enumerate(clouds):
        P = np.asarray(P, dtype=np.float64).reshape(-1, 3)
        P = P[np.all(np.isfinite(P), axis=1)]
        if len(P) == 0:
            continue
        a, e = skin_segments(skeleton, pos[t:t + 1], head_extension)
        d = np.sqrt(skin_distance_squared(a, e, skeleton.radii, P, c, skin)[0])
        share[t] = float(np.mean(d <= near))
        dist[t] = float(np.mean(d))
    return share, dist
