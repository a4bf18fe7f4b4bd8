"""Bone lengths of a person nobody recorded, fitted to the point clouds of several frames.

Scaling the built-in human to a measured height keeps its proportions, and a
stranger's differ: the shared Bandai subjects' legs are 15 % longer than the
built-in's at the same stature, their shoulders sit 4 cm nearer the neck and
their head joint half as high above it. Those differences already cost a
tracker that keeps the built-in's proportions end-effector error *before* it
tracks anything (the error of the best pose of that model fitted to the true
joints; docs/strangers.md), and a wrong leg length shifts the whole body as it
is fitted.

:func:`fit_body` refines ten bone parameters (left and right symmetric)::

    torso       pelvis -> neck                  head      neck -> head
    shoulder_x  half the shoulders' width       shoulder_y  shoulders above the pelvis (torso frame)
    upper_arm, forearm                          hip_x     half the hips' width
    hip_y       hips below the pelvis           thigh, shank

jointly with the poses of F frames (28 DoFs each) by robust least squares on
the clouds (``scipy.optimize.least_squares``, trust-region reflective within
bounds, the soft-L1 loss with scale τ). Residuals, in units of σ (3 cm):

* every point k of frame f: ``(min_b (d_kb − r_b)) / σ``, its distance to the
  nearest bone's skin (``d_kb`` to the bone's axis segment, ``r_b`` its radius);
  the points of one camera lie on the skin's visible side, those of fused
  cameras all round, and both satisfy ``d = r`` (the same for the half and the
  full skin);
* S = 5 samples on every bone's axis: ``max(nn − r_b, 0) / σ`` for their distance
  ``nn`` to the nearest point of the frame, weighted so that the samples count as
  much as half the cloud (the coverage term of
  :class:`artrack.search.annealing.SearchScore`): without it a limb could grow
  into empty space at no cost;
* a weak preference for natural angles (the search score's, σ = 0.8 rad) and
  for the built-in proportions (``log(p / p_built-in) / 0.15``, one point's
  worth each);
* the stature held (``stature_sd``, 1 cm, weighted as the whole cloud): the
  height search of :func:`~.initialisation.initialise` scores whole-body sizes,
  while a cloud says little about where the pelvis sits between the torso and
  the legs; left free, the fit traded torso for leg length and grew a
  simulated stranger too tall (docs/strangers.md).

Bounds, as factors of the height-scaled built-in human: 0.75-1.33 for the
torso and the limbs (adult segment proportions vary by about ±10 %, children's
legs are relatively shorter), 0.4-1.5 for the head and the girdle offsets (where
a skeleton puts its head, shoulder and hip joints differs between conventions
and exporters more than bodies do). Skin radii follow the lengths by the
built-in rule (:func:`artrack.core.humans.skin_radii`, its bounds scaled by the
height).

Speed. The bone parameters do not change the joints' rotations, so the
forward kinematics runs once per pose and the positions are re-accumulated
from the offsets (a 16-point tree walk), and each frame's point and coverage
residuals are one compiled call (:mod:`artrack.initialisation._body_fit_numba`,
its plain reference :func:`skin_residuals_reference`); the Jacobian is by finite differences
with the sparsity pattern given (frame f's residuals depend on the bone
parameters and on frame f's pose only), about 40 evaluations a Jacobian. On
F = 3 frames of 400 points (the initialisation's setting): ~1,500 residuals,
94 unknowns, 20 iterations (its measured time: docs/benchmarks.md).

Shapes: clouds (K_f, 3) metres, canonical frame (+Y up); poses (F, D).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.humans import (BUILTIN_HIP, BUILTIN_LENGTHS, BUILTIN_SHOULDER, BUILTIN_STATURE, human_model,
                           skin_radii)
from ..core.kinematics import forward_kinematics
from ..core.skeleton import Skeleton
from ..errors import ArgumentError

__all__ = ["BodyFit", "fit_body", "body_from_parameters", "PARAMETERS", "builtin_parameters",
           "skin_residuals_reference"]

#: the fitted parameters, in the order of the vector ``p`` (metres)
PARAMETERS = ("torso", "head", "shoulder_x", "shoulder_y", "upper_arm", "forearm", "hip_x", "hip_y", "thigh",
              "shank")
#: bounds as factors of the height-scaled built-in value (see the module docstring)
_BOUNDS = {"torso": (0.75, 1.33), "head": (0.4, 1.5), "shoulder_x": (0.4, 1.5), "shoulder_y": (0.75, 1.33),
           "upper_arm": (0.75, 1.33), "forearm": (0.75, 1.33), "hip_x": (0.4, 1.5), "hip_y": (0.4, 1.5),
           "thigh": (0.75, 1.33), "shank": (0.75, 1.33)}
_SIGMA, _TAU = 0.03, 0.10
_PROPORTION_SD = 0.15  # the weak pull towards the built-in proportions, as a log-ratio
_SAMPLES = 5


def builtin_parameters(height: float) -> np.ndarray:
    """(10,) the built-in human's :data:`PARAMETERS` scaled to ``height`` metres."""
    L = BUILTIN_LENGTHS
    s = height / BUILTIN_STATURE
    return s * np.array([L["torso"], L["head"], BUILTIN_SHOULDER[0], BUILTIN_SHOULDER[1], L["upper_arm"],
                         L["forearm"], BUILTIN_HIP[0], -BUILTIN_HIP[1], L["thigh"], L["shank"]])


def body_from_parameters(p, height: float, name: str | None = None) -> Skeleton:
    """The tracking model of parameters ``p`` (10,), metres; ``height`` scales the skin radii's bounds."""
    p = np.asarray(p, float)
    s = height / BUILTIN_STATURE
    lengths = dict(torso=p[0], head=p[1], upper_arm=p[4], forearm=p[5], thigh=p[8], shank=p[9])
    return human_model(lengths, (p[2], p[3], BUILTIN_SHOULDER[2] * s), (p[6], -p[7], BUILTIN_HIP[2] * s),
                       name=name or f"stranger({height:.2f} m, fitted)", radius_scale=s)


class _Tree:
    """Positions from world rotations and offsets, and the offsets and radii of parameters p."""

    def __init__(self, model: Skeleton, height: float):
        self.parents = np.asarray(model.parents)
        self.bones = np.asarray(model.bones)
        self.s = height / BUILTIN_STATURE
        ix = {n: i for i, n in enumerate(model.joint_names)}
        self.ix = ix
        self.sz, self.hz = BUILTIN_SHOULDER[2] * self.s, BUILTIN_HIP[2] * self.s

    def offsets(self, p):
        ix, J = self.ix, len(self.parents)
        off = np.zeros((J, 3))
        off[ix["neck"]] = (0, p[0], 0)
        off[ix["head"]] = (0, p[1], 0)
        for side, sg in (("l", 1.0), ("r", -1.0)):
            off[ix[f"{side}_shoulder"]] = (sg * p[2], p[3], self.sz)
            off[ix[f"{side}_elbow"]] = (0, -p[4], 0)
            off[ix[f"{side}_wrist"]] = (0, -p[5], 0)
            off[ix[f"{side}_hip"]] = (sg * p[6], -p[7], self.hz)
            off[ix[f"{side}_knee"]] = (0, -p[8], 0)
            off[ix[f"{side}_ankle"]] = (0, -p[9], 0)
        return off

    def positions(self, R, root, off):
        """(F, J, 3) from world rotations R (F, J, 3, 3), root positions (F, 3) and offsets (J, 3)."""
        q = np.empty((R.shape[0], len(self.parents), 3))
        q[:, 0] = root
        for j in range(1, len(self.parents)):
            a = self.parents[j]
            q[:, j] = q[:, a] + R[:, a] @ off[j]
        return q

    def radii(self, off):
        rest = self.positions(np.broadcast_to(np.eye(3), (1, len(self.parents), 3, 3)), np.zeros((1, 3)), off)[0]
        L = np.linalg.norm(rest[self.bones[:, 1]] - rest[self.bones[:, 0]], axis=1)
        return skin_radii(L, self.s)


def skin_residuals_reference(points, a, e, radii, samples):
    """The plain reference of the compiled :func:`artrack.initialisation._body_fit_numba.skin_residuals`:
    ``(point (K,), nn (M,))``, every point's distance to the nearest bone's skin (segments ``a`` → ``e``
    (B, 3), radii (B,)) and every sample's (M, 3) distance to the nearest point."""
    from scipy.spatial import cKDTree

    point = np.min(_segment_distance(points, a, e) - np.asarray(radii)[None], axis=1)
    nn, _ = cKDTree(points).query(np.reshape(samples, (-1, 3)))
    return point, nn


def _segment_distance(P, a, b):
    """(K, B) distance of points P (K, 3) to the segments a -> b (B, 3)."""
    ab = b - a
    t = np.einsum("kbi,bi->kb", P[:, None, :] - a[None], ab) / np.maximum(np.sum(ab * ab, axis=1), 1e-12)
    t = np.clip(t, 0.0, 1.0)
    c = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(P[:, None, :] - c, axis=-1)


@dataclass(frozen=True)
class BodyFit:
    """What :func:`fit_body` found: the model, the frames' poses (F, D), the parameters and the cost."""

    model: Skeleton
    poses: np.ndarray
    parameters: dict
    factors: dict
    cost_before: float
    cost_after: float
    evaluations: int
    seconds: float


def fit_body(model: Skeleton, clouds, poses, height: float, *, max_nfev: int = 60,
             stature_sd: float | None = 0.01, poses_free: bool = True) -> BodyFit:
    """Bone parameters and poses fitted jointly to ``clouds`` (see the module docstring).

    Parameters
    ----------
    model : the starting tracking model (the paper's topology, e.g. :func:`~.initialisation.scaled_human`)
    clouds : F clouds (K_f, 3), metres, canonical frame, the person's points only
    poses : (F, D) starting poses of ``model`` in those frames
    height : the person's measured height (m): the centre of the bounds and of the weak proportion prior
    max_nfev : iterations of the solver at most (each ~40 residual evaluations)
    stature_sd : how firmly (m) the model's standing height (pelvis-neck-head plus hip-knee-ankle, the
        chain :func:`~.initialisation.stature` measures) is held at ``model``'s: the height search
        scores whole-body sizes over the cloud's extent, while a cloud says little about where the
        pelvis sits between torso and legs; None lets it free
    poses_free : fit the poses with the bones (True), or hold them at ``poses`` and fit the ten bone
        parameters alone (a Jacobian of 10 columns instead of ~40: the quick start's, whose poses a local
        anneal refits on the fitted body afterwards)
    """
    import time

    from scipy.optimize import least_squares
    from scipy.sparse import lil_matrix

    from ._body_fit_numba import skin_residuals

    t0 = time.perf_counter()
    clouds = [np.asarray(c, float) for c in clouds]
    poses = np.atleast_2d(np.asarray(poses, float))
    F, D = poses.shape
    if F != len(clouds) or F == 0:
        raise ArgumentError(f"fit_body needs one pose a cloud, got {F} poses and {len(clouds)} clouds")
    if not np.isfinite(height) or height <= 0:
        raise ArgumentError(f"height must be a positive number of metres, got {height}")
    tree = _Tree(model, height)
    p0 = builtin_parameters(height)
    lo_p = p0 * np.array([_BOUNDS[n][0] for n in PARAMETERS])
    hi_p = p0 * np.array([_BOUNDS[n][1] for n in PARAMETERS])
    # the start: the given model's own parameters (its offsets), inside the bounds
    off = np.asarray(model.offsets)
    ix = tree.ix
    start_p = np.array([off[ix["neck"], 1], off[ix["head"], 1], abs(off[ix["l_shoulder"], 0]),
                        off[ix["l_shoulder"], 1], -off[ix["l_elbow"], 1], -off[ix["l_wrist"], 1],
                        abs(off[ix["l_hip"], 0]), -off[ix["l_hip"], 1], -off[ix["l_knee"], 1],
                        -off[ix["l_ankle"], 1]])
    span = hi_p - lo_p
    start_p = np.clip(start_p, lo_p + 1e-3 * span, hi_p - 1e-3 * span)
    lo_t, hi_t = np.asarray(model.lower, float), np.asarray(model.upper, float)
    margin = np.where(np.isfinite(hi_t - lo_t), 1e-4 * (hi_t - lo_t), 0.0)
    start_t = np.clip(poses, lo_t + margin, hi_t - margin)
    rot = np.array([model.joint_types[j] != "root" for j in model.dof_joint])
    pose_w = np.where(rot, np.sqrt(4.0) / 0.8, 0.0)  # sqrt(2 · 4 / (2 · 0.8²)): the search score's term
    B = len(model.bones)
    ts = (np.arange(_SAMPLES) + 0.5) / _SAMPLES
    cov_w = [np.sqrt(0.5 * len(c) / (B * _SAMPLES)) for c in clouds]
    bones = tree.bones
    log_p0 = np.log(p0)
    counts = [len(c) + B * _SAMPLES + D for c in clouds]
    chain = np.array([1.0, 1.0, 0, 0, 0, 0, 0, 1.0, 1.0, 1.0])  # torso, head, hip_y, thigh, shank
    chain0 = float(chain @ start_p)
    hold = 0.0 if stature_sd is None else np.sqrt(sum(len(c) for c in clouds)) * _SIGMA / float(stature_sd)
    n_res = sum(counts) + len(PARAMETERS) + 1
    P_ = len(PARAMETERS)

    fixed = None if poses_free else start_t

    def residuals(x):
        p = x[:P_]
        th = x[P_:].reshape(F, D) if fixed is None else fixed
        # the rotations do not depend on p; the compiled kernel (the start runs it on one thread: for 3 poses
        # more threads cost more than they save)
        pos, R = forward_kinematics(model, th, rotations=True)
        o = tree.offsets(p)
        r_b = tree.radii(o)
        q = tree.positions(R, pos[:, 0], o)
        out = []
        for f in range(F):
            a, e = q[f, bones[:, 0]], q[f, bones[:, 1]]
            S = a[:, None, :] + ts[None, :, None] * (e - a)[:, None, :]  # (B, S, 3)
            d, nn = skin_residuals(clouds[f], a, e, r_b, S)
            out.append(d / _SIGMA)
            out.append(cov_w[f] * np.maximum(nn.reshape(B, -1) - r_b[:, None], 0.0).ravel() / _SIGMA)
            out.append(pose_w * th[f])
        out.append((np.log(p) - log_p0) / _PROPORTION_SD)
        out.append([hold * (chain @ p - chain0) / _SIGMA])
        return np.concatenate(out)

    sparsity = lil_matrix((n_res, P_ + F * D), dtype=int)
    row = 0
    for f in range(F):
        sparsity[row:row + counts[f], :P_] = 1
        sparsity[row:row + counts[f], P_ + f * D:P_ + (f + 1) * D] = 1
        row += counts[f]
    sparsity[row:, :P_] = 1
    x0 = np.concatenate([start_p, start_t.ravel()])
    lo = np.concatenate([lo_p, np.tile(lo_t, F)])
    hi = np.concatenate([hi_p, np.tile(hi_t, F)])
    if fixed is not None:  # the bone parameters alone
        x0, lo, hi, sparsity = x0[:P_], lo[:P_], hi[:P_], sparsity[:, :P_]
    f_scale = _TAU / _SIGMA

    def cost(x):
        r = residuals(x)
        z = (r / f_scale) ** 2
        return float(f_scale ** 2 * np.sum(2 * (np.sqrt(1 + z) - 1)) / 2)

    c0 = cost(x0)
    res = least_squares(residuals, x0, bounds=(lo, hi), jac_sparsity=sparsity, loss="soft_l1", f_scale=f_scale,
                        x_scale="jac", max_nfev=int(max_nfev), method="trf")
    p = res.x[:P_]
    fitted = body_from_parameters(p, height)
    th = fitted.clip(res.x[P_:].reshape(F, D) if fixed is None else fixed)
    return BodyFit(model=fitted, poses=th, parameters=dict(zip(PARAMETERS, map(float, p))),
                   factors=dict(zip(PARAMETERS, map(float, p / p0))), cost_before=c0, cost_after=float(res.cost),
                   evaluations=int(res.nfev), seconds=time.perf_counter() - t0)
