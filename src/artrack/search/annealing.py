"""The annealed pose search behind :func:`artrack.initialisation.start.initialise`.

An annealed particle filter (Deutscher, Blake & Reid, CVPR 2000) over the
tracking model's poses, its score (skin likelihood, coverage, natural pose:
:class:`SearchScore`), a limb-by-limb search (partitioned sampling), local
anneals, the heading from the hips' line (:func:`torso_heading`) and a short
follow-up through the first frames. The method and its cost are described in
:mod:`artrack.initialisation.start`. Poses (N, D) radians/metres in the
canonical frame (+Y up); clouds (K, 3) metres.
"""

from __future__ import annotations

import numpy as np

from ..core.kinematics import forward_kinematics
from ..core.skeleton import Skeleton

__all__ = ["SearchScore", "anneal", "beta_for_ess", "draw_global", "local", "limb_search", "heading_sweep", "follow", "retarget",
           "torso_heading", "set_heading"]


# --------------------------------------------------------------------------- the search's score
class SearchScore:
    """The skin likelihood plus a coverage term: the model's limbs must lie where there are points.

    The point-to-skin likelihood alone charges nothing for a limb in empty
    space (an arm behind the body, or beside it where nothing was seen), so a
    global search from nowhere can park a limb there. The coverage term
    samples ``S`` points on every bone's axis and charges each, like a cloud
    point, ``min(max(d − r_b, 0), τ)² / (2σ²)`` for its distance ``d`` to the
    nearest cloud point (a KD-tree), weighted so that the model's samples
    count as much as half the cloud (with the free-space term below, one compiled pass over the points:
    :meth:`sample_charges`; the KD-tree version is :meth:`sample_charges_reference`). A limb hidden from a
    single camera is
    charged too; in the first frames of a track a person's limbs are rarely
    all hidden, and the tracker itself uses the likelihood alone.

    With one camera (the half skin) a **free-space** term charges, like an
    uncovered sample, every bone sample the camera saw through: all the rays
    of the cloud passing within the bone's radius of it end behind it (see
    :meth:`_free_space`). Without it an arm raised before the chest lies on
    the chest's points and costs nothing.

    An **overlap** term (:mod:`artrack.search.overlap`) charges two parts'
    solids sharing space (an arm folded onto the face, laid into the chest or
    through the other arm; a leg through the other leg) at the scale
    ``overlap_sigma`` (1 cm), each mover sample weighted like a coverage
    sample: the cylinders never fit a body exactly, and without it a limb can
    explain the surplus points of a head or chest larger than the model's
    while its own few points (an arm hanging half hidden beside the body) are
    explained nearly as well by the torso. A third of the sensor's σ, so that
    a configuration no body can take costs more than a misfit of the same
    size: at the sensor's σ the per-limb restarts could keep the folded arm
    (docs/strangers.md).

    A weak Gaussian preference for natural poses (every non-root angle, σ =
    0.8 rad, weight 4: a few points' worth) breaks the front/back ambiguity of
    a cylinder body: seen from behind, a person's bent elbows and knees need
    the shoulders and hips twisted far from rest.
    """

    def __init__(self, model, lik, samples=5, weight=0.5, pose_sd=0.8, pose_weight=4.0, overlap_sigma=0.01):
        from .overlap import Overlap

        self.model, self.lik = model, lik
        # a weak preference for natural poses: limb and trunk angles near the rest pose
        sel = np.array([model.joint_types[j] != "root" for j in model.dof_joint])
        self.pose_w = np.where(sel, pose_weight / (2 * pose_sd ** 2), 0.0)
        self.t = (np.arange(samples) + 0.5) / samples
        self.weight = weight
        self.overlap = None if overlap_sigma is None else Overlap(model, self.t, overlap_sigma, lik.tau)
        self._rays = (None, None, None)

    def log_likelihood(self, theta, points):
        pos = forward_kinematics(self.model, theta)
        ll = self.lik.log_likelihood_positions(pos, points)
        b = self.model.bones
        a, e = pos[:, b[:, 0]], pos[:, b[:, 1]]
        S = a[:, :, None, :] + self.t[None, None, :, None] * (e - a)[:, :, None, :]  # (N, B, S, 3)
        w = self.weight * len(points) / (b.shape[0] * len(self.t))
        c = self._charges(S, points).sum(axis=(1, 2))
        if self.overlap is not None:
            c = c + self.overlap.charge(pos)
        return ll - w * c - (theta * theta) @ self.pose_w

    def _charges(self, S, points):
        """(N, B, S) :meth:`sample_charges` of ``S`` (N, B, S, 3), each bone that sits where it does in every pose
        (a limb's restarts move one limb) charged once: the same numbers, for a fraction of the samples."""
        if len(S) < 2:
            return self.sample_charges(S, points)
        static = np.all(S == S[:1], axis=(0, 2, 3))  # (B,)
        if not static.any():
            return self.sample_charges(S, points)
        out = np.empty(S.shape[:3])
        out[:, static] = self.sample_charges(S[:1, static], points, bones=np.flatnonzero(static))
        if not static.all():
            out[:, ~static] = self.sample_charges(S[:, ~static], points, bones=np.flatnonzero(~static))
        return out

    def sample_charges(self, S, points, k=4, bones=None):
        """(N, B, S) coverage (+ free-space with one camera) charges of the bone samples ``S`` (N, B, S, 3),
        by the compiled one-pass kernel (:mod:`artrack.search._coverage_numba`); the same numbers as
        :meth:`sample_charges_reference`. ``bones``: which of the model's bones the B are (default all)."""
        from ._coverage_numba import sample_charges

        half = getattr(self.lik, "skin", "full") == "half"
        c = self.lik.camera_centre if half else None
        if not half:  # no camera, no rays
            rays, depth = np.zeros((0, 3)), np.zeros(0)
        else:
            if self._rays[0] is not points:
                q = points - c
                depth = np.linalg.norm(q, axis=1)
                self._rays = (points, q / depth[:, None], depth)
            _, rays, depth = self._rays
        radii = self.lik.radii if bones is None else self.lik.radii[bones]
        r = np.broadcast_to(radii[None, :, None], S.shape[:3])
        out = sample_charges(S, r, points, rays, depth, c, k=k, tau=self.lik.tau, sigma=self.lik.sigma)
        return out.reshape(S.shape[:3])

    def sample_charges_reference(self, S, points, k=4):
        """The plain reference of :meth:`sample_charges`: a KD-tree query for the coverage (each sample's
        ``min(max(d − r_b, 0), τ)² / (2σ²)`` for its distance ``d`` to the nearest point) plus, with one
        camera, :meth:`_free_space`."""
        from scipy.spatial import cKDTree

        d, _ = cKDTree(points).query(S.reshape(-1, 3))
        d = d.reshape(S.shape[:3]) - self.lik.radii[None, :, None]
        tau, sig = self.lik.tau, self.lik.sigma
        c = np.minimum(np.maximum(d, 0.0), tau) ** 2 / (2 * sig * sig)
        if getattr(self.lik, "skin", "full") == "half":
            c = c + self._free_space(S, points, k=k)
        return c

    def _free_space(self, S, points, k=4):
        """Charges (N, B, S) for bone samples the one camera saw through: every ray of the cloud passing
        within the bone's radius of the sample ends more than a radius (and 2σ) behind it.

        A limb placed in front of observed points (an arm raised before the chest) explains those points
        as well as the torso would, and the skin likelihood cannot tell; but a camera that saw the chest
        there saw no arm in front of it. The rays are the directions from the camera centre to the points;
        the ``k`` nearest to a sample's direction are checked (angles from a KD-tree of unit vectors).
        """
        from scipy.spatial import cKDTree

        c = self.lik.camera_centre
        q = points - c
        depth = np.linalg.norm(q, axis=1)
        tree = cKDTree(q / depth[:, None])
        v = S.reshape(-1, 3) - c
        ds = np.linalg.norm(v, axis=1)
        chord, j = tree.query(v / ds[:, None], k=k)
        lateral = chord * ds[:, None]  # how far each ray passes from the sample (small angles)
        r = np.broadcast_to(self.lik.radii[None, :, None], S.shape[:3]).reshape(-1)
        near = lateral <= r[:, None]
        behind = np.where(near, depth[j] - ds[:, None], np.inf).min(axis=1)  # the nearest near ray's end
        gap = np.where(np.isfinite(behind), behind - r - 2 * self.lik.sigma, 0.0)
        tau, sig = self.lik.tau, self.lik.sigma
        return (np.minimum(np.maximum(gap, 0.0), tau) ** 2 / (2 * sig * sig)).reshape(S.shape[:3])


# --------------------------------------------------------------------------- the annealed search
def _systematic(w, rng):
    n = len(w)
    c = np.cumsum(w)
    c[-1] = 1.0
    return np.searchsorted(c, (rng.random() + np.arange(n)) / n)


def beta_for_ess(ll, alpha, max_beta=None):
    """``(β, weights)``: normalised weights exp(β ll) (N,) with β chosen so that ESS ≈ α N (bisection on
    log β in [−12, 6], 40 halvings).

    ``ll`` (N,) log-likelihoods, finite or −inf (−inf gets weight 0; at least one must be finite).
    ``max_beta``: an upper bound on β — where the weights exp(max_beta · ll) already keep an ESS of
    α N or more, β = max_beta exactly (the tracker's annealed layers cap β at 1: a likelihood flatter
    than the target needs no sharpening). Without it the bisection runs as the start search has it.
    """
    n = len(ll)
    d = ll - ll.max()

    def w_of(beta):
        w = np.exp(beta * d)
        return w / w.sum()

    lo, hi = -12.0, 6.0
    if max_beta is not None:
        w = w_of(float(max_beta))
        if 1.0 / np.sum(w * w) >= alpha * n:
            return float(max_beta), w
        hi = min(hi, float(np.log(max_beta)))
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        w = w_of(np.exp(mid))
        if 1.0 / np.sum(w * w) > alpha * n:
            lo = mid
        else:
            hi = mid
    beta = float(np.exp(lo))
    return beta, w_of(beta)


def _weights_for_ess(ll, alpha):
    """Normalised weights exp(β ll) with β chosen so that ESS ≈ α N (bisection on log β)."""
    return beta_for_ess(ll, alpha)[1]


def anneal(model, lik, points, particles, rng, layers, alpha=0.5, noise_scale=0.6, mask=None):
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


def draw_global(model, n, centre_xz, root_y, rng, heading=None, heading_spread=np.pi):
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


def local(model, lik, points, theta, rng, n=200, layers=4, mask=None):
    sd = _local_noise(model) if mask is None else _local_noise(model) * mask
    X = theta[None, :] + rng.standard_normal((n, model.n_dof)) * sd
    X[0] = theta
    return anneal(model, lik, points, model.clip(X), rng, layers, mask=mask)


_LIMBS = {"left arm": ("l_shoulder", "l_elbow"), "right arm": ("r_shoulder", "r_elbow"),
          "left leg": ("l_hip", "l_knee"), "right leg": ("r_hip", "r_knee"), "head": ("neck",)}


def limb_search(model, lik, points, theta, rng, n=250, layers=6):
    """Each limb searched over its joint box (the rest held): partitioned sampling (Deutscher 2000's sequel)."""
    best_l = float(lik.log_likelihood(theta[None, :], points)[0])
    for joints in _LIMBS.values():
        dofs = model.joint_dofs(joints)
        X = np.repeat(theta[None, :], n, axis=0)
        for d in dofs:
            lo, hi = model.lower[d], model.upper[d]
            if model.joint_names[model.dof_joint[d]] == "neck":
                lo, hi = 0.5 * lo, 0.5 * hi
            X[1:, d] = rng.uniform(lo, hi, n - 1)
        mask = np.zeros(model.n_dof, bool)
        mask[dofs] = True
        t, ll = anneal(model, lik, points, X, rng, layers, mask=mask)
        if ll > best_l:
            theta, best_l = t, ll
    return theta, best_l


def heading_sweep(model, lik, points, theta, rng, span=np.deg2rad(30), steps=7, n=150):
    """The heading refined on a grid of ``steps`` offsets within ±``span``, each with a short local anneal."""
    best_t, best_l = local(model, lik, points, theta, rng, n=n, layers=5)
    iy = model.dof_index("pelvis.Ry")
    for dy in np.linspace(-span, span, steps):
        if dy == 0.0:
            continue
        t = theta.copy()
        t[iy] += dy
        t, ll = local(model, lik, points, t, rng, n=n, layers=4)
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


def set_heading(model, lik, points, theta, psi, rng, n):
    """``theta`` turned to heading ``psi``, everything but the heading re-fitted (a local anneal)."""
    iy = model.dof_index("pelvis.Ry")
    t = theta.copy()
    t[iy] = psi
    mask = np.ones(model.n_dof, bool)
    mask[iy] = False
    X = t[None, :] + rng.standard_normal((n, model.n_dof)) * _local_noise(model) * mask
    X[0] = t
    return anneal(model, lik, points, model.clip(X), rng, 6, mask=mask)


def follow(model, lik, clouds, theta, rng, n=200, layers=4):
    """Local anneals frame after frame from ``theta`` at frame 0; (poses, summed log-likelihood)."""
    total, poses = 0.0, []
    for P in clouds:
        theta, ll = local(model, lik, P, theta, rng, n, layers)
        total += ll
        poses.append(theta)
    return poses, total


def retarget(theta, old: Skeleton, new: Skeleton, floor_y):
    """The same angles on ``new``, the root raised or lowered to keep the ankles' height."""
    t = theta.copy()
    pa = forward_kinematics(old, theta[None, :])[0]
    pb = forward_kinematics(new, theta[None, :])[0]
    ank = [old.index("l_ankle"), old.index("r_ankle")]
    t[new.dof_index("pelvis.Ty")] += float(pa[ank, 1].min() - pb[ank, 1].min())
    return t
