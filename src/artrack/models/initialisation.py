"""A start from the point clouds alone: body size, place and pose of a person nobody recorded.

:func:`initialise` takes the first frames of a sequence and returns the
tracking model scaled to the person, its pose at frame 0, the floor and the
up axis. Steps (the first three are :mod:`artrack.models.person`):

1. every frame is checked (empty, too few points, NaN: a
   :class:`~artrack.errors.PointCloudError` naming the source and frame) and
   voxel-downsampled to ``search_points`` (default 600) for the search;
2. the up axis and floor (RANSAC), the canonical frame (+Y up), the
   person's cluster in every first frame (clutter ignored);
3. the height ``H`` (floor to the top of the points) gives the first model:
   the built-in human (:func:`artrack.core.humans.default_human`, 1.75 m) with
   every offset and skin radius scaled by ``H / 1.75`` (its anthropometric
   ratios; :func:`scaled_human`);
4. **the pose: an annealed particle filter** (Deutscher, Blake & Reid, CVPR
   2000) over all 28 DoFs. ``n_particles`` (default 500) poses are drawn with
   the heading uniform over 360°, the root on the cluster's centre (x, z) at
   the leg length above the floor (± 8 cm, ± 4 cm), the arms uniform over the
   joint limits, the legs over a walking/kicking sub-box and torso and neck
   near upright. Each of ``layers`` (default 10) layers weighs the particles
   by ``exp(β_m log p(Z | θ))`` (sensor-level σ = 3 cm, τ = 10 cm) with
   ``β_m`` chosen by bisection so that the effective sample size is half the
   particles (Deutscher's survival rate α = 0.5), resamples them
   (systematic) and diffuses them with Gaussian noise of 0.6 × the
   particles' own spread per DoF (shrinking as they agree, floored at 5 mm
   and 0.01 rad). The best pose seen is kept. Because a cylinder body looks
   much the same from the front and from the back, the search is run twice:
   once over all headings and once restricted to the opposite half-turn of
   the first answer (±45°); both hypotheses are then followed through the
   first ``frames`` frames (a short local anneal a frame, 4 layers, 200
   particles) and the one whose summed log-likelihood is higher wins;
5. **the heading, measured**: the cylinder body says little about a turn of
   ±20° (a round torso), so the heading is then set from the cloud itself:
   the horizontal principal axis of the points at hip height is the hips'
   line (:func:`torso_heading`); when it lies within 45° of the search's
   heading the pose is turned to it and re-fitted with the heading held;
6. **the body size, refined**: global scale factors ``0.88 … 1.12`` of the
   height (7 values) and then arm and leg length factors ``0.92 … 1.08``
   (5 values each, torso kept) are each scored by the same local anneal over
   three of the first frames; the best (bounded, so a child of 1.0 m and an
   adult of 2.0 m are both reachable from the measured height) is kept, and
   the frame-0 pose is searched once more locally on the final model.

Cost: the global anneals evaluate ``2 · n_particles · layers`` = 10,000
poses on 600 points (about 1–3 s on 2 cores, the particles being too spread
for the likelihood's pruning); the hypothesis and size checks about
``(2 + 7 + 10) · 3 · 4 · 200`` ≈ 45,000 more (mostly pruned, a few seconds).
A deterministic function of the clouds and the ``rng``.

Shapes and units: clouds (K, 3) metres in the input frame; ``theta0`` (D,)
in the canonical frame (``points @ rotation.T``, +Y up, the floor, if seen,
at ``floor_height``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.humans import default_human
from ..core.kinematics import forward_kinematics
from ..core.skeleton import Skeleton
from ..errors import ArgumentError
from .likelihood import HalfCylinderLikelihood
from .person import (UP_AXES, check_frame, estimate_height, find_floor, find_person, principal_up, up_rotation,
                     voxel_downsample)

__all__ = ["Initialisation", "initialise", "scaled_human", "stature", "torso_heading", "DEFAULT_STATURE"]

#: height of the built-in human, metres
DEFAULT_STATURE = 1.75
_REST_HEAD_ANKLE = None  # the built-in human's rest (head − ankle) height, filled lazily


def _rest(model: Skeleton) -> np.ndarray:
    return forward_kinematics(model, model.zero_pose()[None, :])[0]


def stature(model: Skeleton) -> float:
    """The height (m) of a tracking model: its rest head-above-ankle height × the built-in human's ratio.

    The built-in human is 1.75 m tall; its rest head joint lies 1.57 m above its
    ankles, so a model's stature is (head − ankle) × 1.75 / 1.57.
    """
    global _REST_HEAD_ANKLE
    if _REST_HEAD_ANKLE is None:
        d = default_human()
        p = _rest(d)
        _REST_HEAD_ANKLE = float(p[d.index("head"), 1] - 0.5 * (p[d.index("l_ankle"), 1] + p[d.index("r_ankle"), 1]))
    p = _rest(model)
    h = float(p[model.index("head"), 1] - 0.5 * (p[model.index("l_ankle"), 1] + p[model.index("r_ankle"), 1]))
    return h * DEFAULT_STATURE / _REST_HEAD_ANKLE


_GROUPS = {"arms": ("l_elbow", "l_wrist", "r_elbow", "r_wrist"),
           "legs": ("l_knee", "l_ankle", "r_knee", "r_ankle")}


def scaled_human(height: float, arms: float = 1.0, legs: float = 1.0) -> Skeleton:
    """The built-in human scaled to ``height`` metres, its arm and leg segments by the extra factors."""
    if not (np.isfinite(height) and 0.5 <= height <= 2.6):
        raise ArgumentError(f"height must be between 0.5 and 2.6 m, got {height}")
    base = default_human()
    s = height / DEFAULT_STATURE
    off = base.offsets * s
    for group, f in (("arms", arms), ("legs", legs)):
        for name in _GROUPS[group]:
            off[base.index(name)] *= f
    model = base.replace(offsets=off, name=f"stranger({height:.2f} m)")
    # skin radii: the built-in proportions, scaled with the body
    return model.with_radii(base.radii * s)


@dataclass(frozen=True, eq=False)
class Initialisation:
    """What :func:`initialise` found.

    Attributes
    ----------
    model : Skeleton — the tracking model scaled to the person
    theta0 : (D,) — the pose of frame 0, canonical frame
    rotation : (3, 3) — canonical-from-input rotation (points_canonical = points @ rotation.T)
    up_axis : str — "y", "z", "-y" or "-z": the input's up axis
    up_source : str — "floor" (a RANSAC floor plane), "principal-axis" or "given"
    floor_height : float or None — the floor's height in the canonical frame, metres
    height : float — the person's height (stature of ``model``), metres
    heading : float — the root's heading about +Y, radians in [0, 2π) (0 faces +Z)
    root : (3,) — the root (pelvis) position in the input frame, metres
    skin : str — the skin the search used ("half" or "full")
    diagnostics : dict — JSON-ready details (measured height, scores, clusters, seconds)
    """

    model: Skeleton
    theta0: np.ndarray
    rotation: np.ndarray
    up_axis: str
    up_source: str
    floor_height: float | None
    height: float
    heading: float
    root: np.ndarray
    skin: str
    diagnostics: dict = field(default_factory=dict)

    def to_canonical(self, points) -> np.ndarray:
        """Points (K, 3) of the input frame in the canonical frame."""
        return np.asarray(points, float) @ self.rotation.T


# --------------------------------------------------------------------------- the search's score
class _SearchScore:
    """The skin likelihood plus a coverage term: the model's limbs must lie where there are points.

    The point-to-skin likelihood alone charges nothing for a limb in empty
    space (an arm behind the body, or beside it where nothing was seen), so a
    global search from nowhere can park a limb there. The coverage term
    samples ``S`` points on every bone's axis and charges each, like a cloud
    point, ``min(max(d − r_b, 0), τ)² / (2σ²)`` for its distance ``d`` to the
    nearest cloud point (a KD-tree), weighted so that the model's samples
    count as much as half the cloud. A limb hidden from a single camera is
    charged too; in the first frames of a track a person's limbs are rarely
    all hidden, and the tracker itself uses the likelihood alone.

    A weak Gaussian preference for natural poses (every non-root angle, σ =
    0.8 rad, weight 4: a few points' worth) breaks the front/back ambiguity of
    a cylinder body: seen from behind, a person's bent elbows and knees need
    the shoulders and hips twisted far from rest.
    """

    def __init__(self, model, lik, samples=5, weight=0.5, pose_sd=0.8, pose_weight=4.0):
        self.model, self.lik = model, lik
        # a weak preference for natural poses: limb and trunk angles near the rest pose
        sel = np.array([model.joint_types[j] != "root" for j in model.dof_joint])
        self.pose_w = np.where(sel, pose_weight / (2 * pose_sd ** 2), 0.0)
        self.t = (np.arange(samples) + 0.5) / samples
        self.weight = weight
        self._tree = (None, None)

    def log_likelihood(self, theta, points):
        from scipy.spatial import cKDTree

        pos = forward_kinematics(self.model, theta)
        ll = self.lik.log_likelihood_positions(pos, points)
        if self._tree[0] is not points:
            self._tree = (points, cKDTree(points))
        b = self.model.bones
        a, e = pos[:, b[:, 0]], pos[:, b[:, 1]]
        S = a[:, :, None, :] + self.t[None, None, :, None] * (e - a)[:, :, None, :]  # (N, B, S, 3)
        d, _ = self._tree[1].query(S.reshape(-1, 3))
        d = d.reshape(S.shape[:3]) - self.lik.radii[None, :, None]
        tau, sig = self.lik.tau, self.lik.sigma
        c = np.minimum(np.maximum(d, 0.0), tau) ** 2 / (2 * sig * sig)
        w = self.weight * len(points) / (b.shape[0] * len(self.t))
        return ll - w * c.sum(axis=(1, 2)) - (theta * theta) @ self.pose_w


# --------------------------------------------------------------------------- the annealed search
def _systematic(w, rng):
    n = len(w)
    c = np.cumsum(w)
    c[-1] = 1.0
    return np.searchsorted(c, (rng.random() + np.arange(n)) / n)


def _weights_for_ess(ll, alpha):
    """Normalised weights exp(β ll) with β chosen so that ESS ≈ α N (bisection on log β)."""
    n = len(ll)
    d = ll - ll.max()

    def w_of(beta):
        w = np.exp(beta * d)
        return w / w.sum()

    lo, hi = -12.0, 6.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        w = w_of(np.exp(mid))
        if 1.0 / np.sum(w * w) > alpha * n:
            lo = mid
        else:
            hi = mid
    return w_of(np.exp(lo))


def _anneal(model, lik, points, particles, rng, layers, alpha=0.5, noise_scale=0.6, mask=None):
    """Annealed particle filter from ``particles`` (N, D); returns (best theta (D,), best log-lik).

    ``mask`` (D,) bool: only those DoFs are diffused (the others stay as given).
    """
    lower = np.where(np.isfinite(model.lower), model.lower, -np.inf)
    upper = np.where(np.isfinite(model.upper), model.upper, np.inf)
    trans = model.dof_kind == 1
    floor = np.where(trans, 0.005, 0.01)
    best_t, best_l = None, -np.inf
    X = np.clip(particles, lower, upper)
    for m in range(layers):
        ll = lik.log_likelihood(X, points)
        i = int(np.argmax(ll))
        if ll[i] > best_l:
            best_l, best_t = float(ll[i]), X[i].copy()
        if m == layers - 1:
            break
        w = _weights_for_ess(ll, alpha)
        mean = w @ X
        sd = np.sqrt(np.maximum(w @ (X - mean) ** 2, 0.0))
        X = X[_systematic(w, rng)]
        step = rng.standard_normal(X.shape) * np.maximum(noise_scale * sd, floor)
        X = X + (step if mask is None else step * mask)
        X = np.clip(X, lower, upper)
    return best_t, best_l


def _draw_global(model, n, centre_xz, root_y, rng, heading=None, heading_spread=np.pi):
    """Initial particles of the global search (see the module docstring)."""
    D = model.n_dof
    X = np.zeros((n, D))
    lo, hi = model.lower, model.upper

    def put(name, values):
        X[:, model.dof_index(name)] = values

    put("pelvis.Tx", centre_xz[0] + 0.08 * rng.standard_normal(n))
    put("pelvis.Tz", centre_xz[1] + 0.08 * rng.standard_normal(n))
    put("pelvis.Ty", root_y + 0.04 * rng.standard_normal(n))
    if heading is None:
        put("pelvis.Ry", rng.uniform(0.0, 2 * np.pi, n))
    else:
        put("pelvis.Ry", heading + rng.uniform(-heading_spread, heading_spread, n))
    put("pelvis.Rx", 0.08 * rng.standard_normal(n))
    put("pelvis.Rz", 0.08 * rng.standard_normal(n))
    for ax in "XZY":
        put(f"spine.R{ax.lower()}", 0.1 * rng.standard_normal(n))
        put(f"neck.R{ax.lower()}", 0.15 * rng.standard_normal(n))
    for side in "lr":
        for j in (f"{side}_shoulder", f"{side}_elbow"):
            for d in range(D):
                if model.dof_joint[d] == model.index(j):
                    X[:, d] = rng.uniform(lo[d], hi[d], n)
        sgn = 1.0 if side == "l" else -1.0
        put(f"{side}_hip.Rz", sgn * rng.uniform(-0.2, 0.6, n))
        put(f"{side}_hip.Rx", rng.uniform(-1.3, 0.3, n))
        put(f"{side}_hip.Ry", 0.2 * rng.standard_normal(n))
        put(f"{side}_knee.Rx", rng.uniform(0.0, 1.3, n))
    return model.clip(X)


def _local_noise(model):
    """Per-DoF std of the local anneals' first particles: 3 cm, 0.05 rad (0.15 rad for the limbs)."""
    sd = np.where(model.dof_kind == 1, 0.03, 0.05)
    limbs = [i for i, n in enumerate(model.dof_names) if n.split(".")[0][2:] in ("shoulder", "elbow", "hip", "knee")]
    sd[limbs] = 0.15
    sd[model.dof_index("pelvis.Ry")] = 0.15  # the heading is the least certain of the root's angles
    return sd


def _local(model, lik, points, theta, rng, n=200, layers=4, mask=None):
    sd = _local_noise(model) if mask is None else _local_noise(model) * mask
    X = theta[None, :] + rng.standard_normal((n, model.n_dof)) * sd
    X[0] = theta
    return _anneal(model, lik, points, model.clip(X), rng, layers, mask=mask)


_LIMBS = {"left arm": ("l_shoulder", "l_elbow"), "right arm": ("r_shoulder", "r_elbow"),
          "left leg": ("l_hip", "l_knee"), "right leg": ("r_hip", "r_knee"), "head": ("neck",)}


def _limb_search(model, lik, points, theta, rng, n=250, layers=6):
    """Each limb searched over its joint box (the rest held): partitioned sampling (Deutscher 2000's sequel)."""
    best_l = float(lik.log_likelihood(theta[None, :], points)[0])
    for joints in _LIMBS.values():
        dofs = [d for d in range(model.n_dof) if model.joint_names[model.dof_joint[d]] in joints]
        X = np.repeat(theta[None, :], n, axis=0)
        for d in dofs:
            lo, hi = model.lower[d], model.upper[d]
            if model.joint_names[model.dof_joint[d]] == "neck":
                lo, hi = 0.5 * lo, 0.5 * hi
            X[1:, d] = rng.uniform(lo, hi, n - 1)
        mask = np.zeros(model.n_dof, bool)
        mask[dofs] = True
        t, ll = _anneal(model, lik, points, X, rng, layers, mask=mask)
        if ll > best_l:
            theta, best_l = t, ll
    return theta, best_l


def _heading_sweep(model, lik, points, theta, rng, span=np.deg2rad(30), steps=7, n=150):
    """The heading refined on a grid of ``steps`` offsets within ±``span``, each with a short local anneal."""
    best_t, best_l = _local(model, lik, points, theta, rng, n=n, layers=5)
    iy = model.dof_index("pelvis.Ry")
    for dy in np.linspace(-span, span, steps):
        if dy == 0.0:
            continue
        t = theta.copy()
        t[iy] += dy
        t, ll = _local(model, lik, points, t, rng, n=n, layers=4)
        if ll > best_l:
            best_t, best_l = t, ll
    return best_t, best_l


def torso_heading(points, ground: float, height: float, near: float):
    """The heading (rad) of the body's lateral axis at hip height, the one of its two senses nearest ``near``.

    The points between 50 % and 62 % of the height above ``ground`` (hips and
    pelvis; hanging hands lie beside them) are wider than deep, whether one
    camera sees their front or fused cameras see them all round: their
    horizontal principal axis is the hips' line, and the facing direction is
    perpendicular to it (up to a half-turn, settled by ``near``). None when too
    few points or no clear axis (the spread across under 1.5 × the spread along).
    """
    y = points[:, 1] - ground
    band = points[(y >= 0.5 * height) & (y <= 0.62 * height)][:, [0, 2]]
    if len(band) < 20:
        return None
    w, V = np.linalg.eigh(np.cov((band - band.mean(axis=0)).T))
    if w[1] < 2.25 * max(w[0], 1e-12):
        return None
    lateral = V[:, 1]
    fx, fz = lateral[1], -lateral[0]  # the forward direction, perpendicular to the hips' line
    psi = np.arctan2(fx, fz)
    for cand in (psi, psi + np.pi):
        if abs(np.angle(np.exp(1j * (cand - near)))) <= np.pi / 2:
            return float(near + np.angle(np.exp(1j * (cand - near))))
    return None


def _set_heading(model, lik, points, theta, psi, rng, n):
    """``theta`` turned to heading ``psi``, everything but the heading re-fitted (a local anneal)."""
    iy = model.dof_index("pelvis.Ry")
    t = theta.copy()
    t[iy] = psi
    mask = np.ones(model.n_dof, bool)
    mask[iy] = False
    X = t[None, :] + rng.standard_normal((n, model.n_dof)) * _local_noise(model) * mask
    X[0] = t
    return _anneal(model, lik, points, model.clip(X), rng, 6, mask=mask)


def _follow(model, lik, clouds, theta, rng, n=200, layers=4):
    """Local anneals frame after frame from ``theta`` at frame 0; (poses, summed log-likelihood)."""
    total, poses = 0.0, []
    for P in clouds:
        theta, ll = _local(model, lik, P, theta, rng, n, layers)
        total += ll
        poses.append(theta)
    return poses, total


def _retarget(theta, old: Skeleton, new: Skeleton, floor_y):
    """The same angles on ``new``, the root raised or lowered to keep the ankles' height."""
    t = theta.copy()
    pa = forward_kinematics(old, theta[None, :])[0]
    pb = forward_kinematics(new, theta[None, :])[0]
    ank = [old.index("l_ankle"), old.index("r_ankle")]
    t[new.dof_index("pelvis.Ty")] += float(pa[ank, 1].min() - pb[ank, 1].min())
    return t


# --------------------------------------------------------------------------- entry point
def initialise(points_frames, *, rng: np.random.Generator, skin: str = "full", camera_centre=None,
               up: str | None = None, frames: int = 5, n_particles: int = 500, layers: int = 10,
               search_points: int = 600, refine: bool = True, source: str | None = None) -> Initialisation:
    """Body size, place and pose of the person in the first frames of a sequence.

    Parameters
    ----------
    points_frames : sequence of (K_t, 3) clouds, metres (the first ``frames`` are used)
    rng : numpy.random.Generator
    skin : "half" (one camera at ``camera_centre``, input frame) or "full"
    up : None (find it), or "y", "z", "-y", "-z"
    frames : how many first frames to use (≥ 1)
    n_particles, layers : the global anneal's size (see the module docstring)
    search_points : points a frame the search works on (voxel-downsampled)
    refine : refine the body size over the frames (else the measured height alone)
    source : the file the clouds came from, for error messages
    """
    import time

    if not isinstance(rng, np.random.Generator):
        raise TypeError("rng must be a numpy.random.Generator")
    if skin not in ("half", "full"):
        raise ArgumentError(f"skin must be 'half' or 'full', got {skin!r}")
    if skin == "half" and camera_centre is None:
        raise ArgumentError("the half-cylinder skin needs the camera centre")
    if up is not None and up not in UP_AXES:
        raise ArgumentError(f"up must be one of {', '.join(UP_AXES)}, got {up!r}")
    if int(frames) < 1:
        raise ArgumentError(f"frames must be at least 1, got {frames}")
    where = source or "the point clouds"
    t0 = time.perf_counter()
    clouds = list(points_frames)[: int(frames)]
    if not clouds:
        raise ArgumentError(f"{where}: no frames to start from")
    raw = [check_frame(c, f"{where} (frame {t})") for t, c in enumerate(clouds)]
    # up axis and floor, from the first frame
    floor = find_floor(raw[0], rng)
    if up is not None:
        up_vec = np.asarray(UP_AXES[up], float)
        up_source, up_name = "given", up
        if floor is not None and float(floor.normal @ up_vec) < np.cos(np.deg2rad(25)):
            floor = None  # the plane found is not a floor of the given up axis
    elif floor is not None:
        up_vec, up_source, up_name = floor.normal, "floor", floor.axis
    else:
        up_name = principal_up(raw[0])
        up_vec, up_source = np.asarray(UP_AXES[up_name], float), "principal-axis"
    R = up_rotation(floor.normal if floor is not None else up_vec)
    floor_y = None if floor is None else float(floor.offset)  # n·x = d -> canonical y = d
    canon = [P @ R.T for P in raw]
    persons, info = [], None
    for t, P in enumerate(canon):
        C, inf = find_person(P, floor_y, f"{where} (frame {t})")
        persons.append(voxel_downsample(C, search_points))
        info = info or inf
    measured = estimate_height(persons, floor_y)
    height0 = float(np.clip(measured, 0.9, 2.2))
    cam = None if camera_centre is None else R @ np.asarray(camera_centre, float).reshape(3)

    def lik_for(model):
        return _SearchScore(model, HalfCylinderLikelihood(model, cam, sigma=0.03, tau=0.10, skin=skin))

    model = scaled_human(height0)
    lik = lik_for(model)
    P0 = persons[0]
    centre = np.median(P0[:, [0, 2]], axis=0)
    ground = floor_y if floor_y is not None else float(np.percentile(P0[:, 1], 0.3))
    base = _rest(model)
    leg = float(base[0, 1] - base[model.index("l_ankle"), 1])
    root_y = ground + leg + 0.02 * height0 / DEFAULT_STATURE
    # global anneal over all headings, then the opposite half-turn of its answer
    X = _draw_global(model, n_particles, centre, root_y, rng)
    tick = {"start": time.perf_counter() - t0}
    # one anneal over all headings, then one in each other quarter-turn of its answer; each hypothesis is
    # polished (limbs one by one, then a local anneal) and scored on frame 0; the two best are followed
    # through the first frames and the better sum wins
    ta, _ = _anneal(model, lik, P0, _draw_global(model, n_particles, centre, root_y, rng), rng, layers)
    iy = model.dof_index("pelvis.Ry")
    ya = float(ta[iy])
    psi = torso_heading(P0, ground, height0, ya)
    n_loc = max(60, (3 * n_particles) // 5)  # the polishing anneals' size, in proportion to the search's
    scored = []
    if psi is not None:
        # the hips' line fixes the heading up to a half-turn: both senses, each fitted with its heading held
        held = np.ones(model.n_dof, bool)
        held[iy] = False
        for h in (psi, psi + np.pi):
            X = _draw_global(model, n_particles // 2, centre, root_y, rng, heading=h, heading_spread=0.0)
            t, _ = _anneal(model, lik, P0, X, rng, layers, mask=held)
            for _ in range(2):
                t, _ = _limb_search(model, lik, P0, t, rng, n=n_loc // 2 + 10)
                t, ll = _local(model, lik, P0, t, rng, n=n_loc, layers=6, mask=held)
            scored.append((ll, t))
    else:
        cands = [ta]
        for q in (1, 2, 3):
            X = _draw_global(model, n_particles // 2, centre, root_y, rng, heading=ya + q * np.pi / 2,
                             heading_spread=np.pi / 4)
            cands.append(_anneal(model, lik, P0, X, rng, layers)[0])
        for t in cands:
            t, _ = _limb_search(model, lik, P0, t, rng, n=n_loc // 2 + 10)
            t, ll = _local(model, lik, P0, t, rng, n=n_loc, layers=6)
            scored.append((ll, t))
    scored.sort(key=lambda c: -c[0])
    tick["global"] = time.perf_counter() - t0
    followed = [_follow(model, lik, persons, t, rng, n=(2 * n_loc) // 3) for _, t in scored[:2]]
    best = int(np.argmax([f[1] for f in followed]))
    poses = followed[best][0]
    tick["hypotheses"] = time.perf_counter() - t0
    hyp = [{"heading_deg": float(np.rad2deg(t[model.dof_index("pelvis.Ry")])) % 360, "frame0": float(ll),
            "frames": float(followed[i][1]) if i < 2 else None} for i, (ll, t) in enumerate(scored)]
    sizes = {}
    height, arms, legs = height0, 1.0, 1.0
    check = sorted({0, len(persons) // 2, len(persons) - 1})
    if refine:
        def score(h, a, g):
            m = scaled_human(h, a, g)
            lk = lik_for(m)
            return sum(_local(m, lk, persons[t], _retarget(poses[t], model, m, floor_y), rng, n=(2 * n_loc) // 3)[1]
                       for t in check)

        grid = [float(np.clip(height0 * f, 0.95, 2.15)) for f in np.linspace(0.88, 1.12, 7)]
        s = [score(h, 1.0, 1.0) for h in grid]
        height = grid[int(np.argmax(s))]
        sizes["height"] = dict(zip([round(h, 3) for h in grid], [round(v, 1) for v in s]))
        f5 = np.linspace(0.92, 1.08, 5)
        s = [score(height, a, 1.0) for a in f5]
        arms = float(f5[int(np.argmax(s))])
        s = [score(height, arms, g) for g in f5]
        legs = float(f5[int(np.argmax(s))])
    tick["size"] = time.perf_counter() - t0
    final = scaled_human(height, arms, legs)
    lik_final = lik_for(final)
    theta0, ll0 = _local(final, lik_final, P0, _retarget(poses[0], model, final, floor_y), rng, n=n_loc, layers=6)
    theta0, ll0 = _limb_search(final, lik_final, P0, theta0, rng, n=n_loc // 2 + 10)
    theta0, ll0 = _heading_sweep(final, lik_final, P0, theta0, rng, n=n_loc // 2)
    psi = torso_heading(P0, ground, stature(final), float(theta0[iy]))
    if psi is not None and abs(psi - theta0[iy]) <= np.deg2rad(45):
        theta0, ll0 = _set_heading(final, lik_final, P0, theta0, psi, rng, n_loc)
    theta0 = final.clip(theta0)
    heading = float(np.mod(theta0[final.dof_index("pelvis.Ry")], 2 * np.pi))
    root_c = forward_kinematics(final, theta0[None, :])[0, 0]
    diag = {"measured_height_m": measured, "arm_factor": arms, "leg_factor": legs,
            "heading_hypotheses": hyp, "size_scores": sizes, "log_likelihood_frame0": ll0,
            "frames_used": len(persons), "search_points": int(len(P0)),
            "floor_inliers": None if floor is None else floor.inliers,
            "clusters_frame0": info["clusters"] if info else [], "stage_seconds": tick, "seconds": time.perf_counter() - t0}
    return Initialisation(model=final, theta0=theta0, rotation=R, up_axis=up_name, up_source=up_source,
                          floor_height=floor_y, height=stature(final), heading=heading, root=R.T @ root_c,
                          skin=skin, diagnostics=diag)
