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
from the offsets (a compiled 16-point tree walk,
:func:`artrack.initialisation._body_fit_numba.tree_positions`, its plain
reference :meth:`_Tree.positions`), and each frame's point and coverage
residuals are one compiled call (:mod:`artrack.initialisation._body_fit_numba`,
its plain reference :func:`skin_residuals_reference`). The Jacobian is scipy's
sparse 2-point finite differences (frame f's residuals depend on the bone
parameters and on frame f's pose only): the same steps, quotients and csr
layout that ``least_squares`` builds from ``jac_sparsity``, but all ~40
perturbed points of one Jacobian evaluated in one batch (:class:`_Problem`;
``fit_body(..., jacobian="scipy")`` keeps scipy's own differencing as the
reference). On F = 3 frames of 400 points (the initialisation's setting):
~1,500 residuals, 94 unknowns, 20 iterations (its measured time:
docs/benchmarks.md).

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
        self._eye = None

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
        """(F, J, 3) from world rotations R (F, J, 3, 3), root positions (F, 3) and offsets (J, 3): the plain
        reference of :func:`._body_fit_numba.tree_positions`."""
        q = np.empty((R.shape[0], len(self.parents), 3))
        q[:, 0] = root
        for j in range(1, len(self.parents)):
            a = self.parents[j]
            q[:, j] = q[:, a] + R[:, a] @ off[j]
        return q

    def radii(self, off):
        """(B,) the skin radii of offsets ``off`` (J, 3): the built-in rule on the rest pose's bone lengths."""
        rest = self.positions(np.broadcast_to(np.eye(3), (1, len(self.parents), 3, 3)), np.zeros((1, 3)), off)[0]
        return self._radii_of(rest)

    def fast_radii(self, off):
        """:meth:`radii` with the compiled tree walk (:func:`._body_fit_numba.tree_positions`)."""
        from ._body_fit_numba import tree_positions

        if self._eye is None:
            self._eye = np.ascontiguousarray(np.broadcast_to(np.eye(3), (1, len(self.parents), 3, 3)))
        return self._radii_of(tree_positions(self._eye, np.zeros((1, 3)), off, self.parents)[0])

    def _radii_of(self, rest):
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
             stature_sd: float | None = 0.01, poses_free: bool = True, jacobian: str = "batched") -> BodyFit:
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
    jacobian : "batched" (default): scipy's 2-point finite differences, every perturbed point of one
        Jacobian evaluated in one batched compiled call (:meth:`_Problem.jacobian`); "scipy": the plain
        reference, ``least_squares`` differencing the numpy residuals itself (``jac_sparsity``). The two
        give the same fit to rounding.
    """
    import time

    from scipy.optimize import least_squares

    t0 = time.perf_counter()
    if jacobian not in ("batched", "scipy"):
        raise ArgumentError(f"jacobian must be 'batched' or 'scipy', got {jacobian!r}")
    pb = _Problem(model, clouds, poses, height, stature_sd=stature_sd, poses_free=poses_free)
    F, D, P_ = pb.F, pb.D, len(PARAMETERS)
    if jacobian == "scipy":
        fun, jac = pb.residuals_reference, dict(jac_sparsity=pb.sparsity)
    else:
        fun, jac = pb.residuals, dict(jac=pb.jacobian)
    f_scale = _TAU / _SIGMA

    def cost(x):
        r = fun(x)
        z = (r / f_scale) ** 2
        return float(f_scale ** 2 * np.sum(2 * (np.sqrt(1 + z) - 1)) / 2)

    c0 = cost(pb.x0)
    res = least_squares(fun, pb.x0, bounds=(pb.lo, pb.hi), loss="soft_l1", f_scale=f_scale, x_scale="jac",
                        max_nfev=int(max_nfev), method="trf", **jac)
    p = res.x[:P_]
    fitted = body_from_parameters(p, height)
    th = fitted.clip(res.x[P_:].reshape(F, D) if pb.fixed is None else pb.fixed)
    return BodyFit(model=fitted, poses=th, parameters=dict(zip(PARAMETERS, map(float, p))),
                   factors=dict(zip(PARAMETERS, map(float, p / pb.p0))), cost_before=c0,
                   cost_after=float(res.cost), evaluations=int(res.nfev), seconds=time.perf_counter() - t0)


class _Problem:
    """The bone fit's least-squares problem: unknowns ``x`` = (10 bone parameters, F·D pose angles), bounds,
    residuals (compiled, and the plain numpy reference) and the finite-difference Jacobian.

    The Jacobian (:meth:`jacobian`) is the one ``least_squares`` builds with ``jac_sparsity``
    (``scipy.optimize._numdiff``, 2-point): the same steps (relative ``√eps · max(1, |x|)``, turned back or
    shortened at the bounds), the same quotients ``(f(x + h e) − f(x)) / ((x + h) − x)`` on the same sparsity
    pattern, the same csr layout. Scipy perturbs one group of columns an evaluation (each bone parameter
    alone, one pose angle of every frame together: a frame's residuals depend on the bones and its own pose
    only); here all perturbed points are evaluated in one batch: the bone columns share one forward kinematics
    (the rotations do not depend on the bone parameters), the pose columns one batched forward kinematics of
    F·D poses, and every frame evaluation one compiled call (:func:`._body_fit_numba.frame_residuals`).
    """

    def __init__(self, model: Skeleton, clouds, poses, height: float, *, stature_sd, poses_free):
        clouds = [np.asarray(c, float) for c in clouds]
        poses = np.atleast_2d(np.asarray(poses, float))
        F, D = poses.shape
        if F != len(clouds) or F == 0:
            raise ArgumentError(f"fit_body needs one pose a cloud, got {F} poses and {len(clouds)} clouds")
        if not np.isfinite(height) or height <= 0:
            raise ArgumentError(f"height must be a positive number of metres, got {height}")
        self.model, self.clouds, self.F, self.D = model, clouds, F, D
        self.tree = tree = _Tree(model, height)
        self.p0 = p0 = builtin_parameters(height)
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
        self.pose_w = np.where(rot, np.sqrt(4.0) / 0.8, 0.0)  # sqrt(2 · 4 / (2 · 0.8²)): the search score's term
        self.B = B = len(model.bones)
        self.ts = (np.arange(_SAMPLES) + 0.5) / _SAMPLES
        self.cov_w = [np.sqrt(0.5 * len(c) / (B * _SAMPLES)) for c in clouds]
        self.bones = tree.bones
        self.log_p0 = np.log(p0)
        self.counts = counts = [len(c) + B * _SAMPLES + D for c in clouds]
        self.chain = chain = np.array([1.0, 1.0, 0, 0, 0, 0, 0, 1.0, 1.0, 1.0])  # torso, head, hip_y, thigh, shank
        self.chain0 = float(chain @ start_p)
        self.hold = 0.0 if stature_sd is None else np.sqrt(sum(len(c) for c in clouds)) * _SIGMA / float(stature_sd)
        n_res = sum(counts) + len(PARAMETERS) + 1
        P_ = len(PARAMETERS)
        self.fixed = None if poses_free else start_t
        # the sparsity pattern: frame f's rows depend on the bone parameters and frame f's pose only, the last
        # rows on the bone parameters only
        mask = np.zeros((n_res, P_ + F * D), bool)
        row = 0
        for f in range(F):
            mask[row:row + counts[f], :P_] = True
            mask[row:row + counts[f], P_ + f * D:P_ + (f + 1) * D] = True
            row += counts[f]
        mask[row:, :P_] = True
        x0 = np.concatenate([start_p, start_t.ravel()])
        lo = np.concatenate([lo_p, np.tile(lo_t, F)])
        hi = np.concatenate([hi_p, np.tile(hi_t, F)])
        if self.fixed is not None:  # the bone parameters alone
            x0, lo, hi, mask = x0[:P_], lo[:P_], hi[:P_], mask[:, :P_]
        self.x0, self.lo, self.hi, self.mask, self.n_res = x0, lo, hi, mask, n_res
        # the compiled path's layout: the clouds stacked, each frame's rows (points, coverage, pose prior)
        self.points = np.concatenate(clouds) if clouds else np.zeros((0, 3))
        self.starts = np.concatenate([[0], np.cumsum([len(c) for c in clouds])]).astype(np.int64)
        self.row0 = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)  # (F + 1,) each frame's first row
        self.cov_w_arr = np.asarray(self.cov_w, float)
        self._last = (None, None)  # the last residuals evaluated: least_squares asks for J where it has f
        self._layout = None

    # ----------------------------------------------------------------------------------------- residuals
    def _split(self, x):
        P_ = len(PARAMETERS)
        return x[:P_], (x[P_:].reshape(self.F, self.D) if self.fixed is None else self.fixed)

    def _tail(self, p):
        """The bone-parameter rows: the proportion prior and the stature held."""
        return np.concatenate([(np.log(p) - self.log_p0) / _PROPORTION_SD,
                               [self.hold * (self.chain @ p - self.chain0) / _SIGMA]])

    def residuals_reference(self, x):
        """(n_res,) the residuals in numpy (the tree walk and one frame a call): the plain reference."""
        from ._body_fit_numba import skin_residuals

        p, th = self._split(x)
        tree, bones, ts, B = self.tree, self.bones, self.ts, self.B
        pos, R = forward_kinematics(self.model, th, rotations=True)  # the rotations do not depend on p
        o = tree.offsets(p)
        r_b = tree.radii(o)
        q = tree.positions(R, pos[:, 0], o)
        out = []
        for f in range(self.F):
            a, e = q[f, bones[:, 0]], q[f, bones[:, 1]]
            S = a[:, None, :] + ts[None, :, None] * (e - a)[:, None, :]  # (B, S, 3)
            d, nn = skin_residuals(self.clouds[f], a, e, r_b, S)
            out.append(d / _SIGMA)
            out.append(self.cov_w[f] * np.maximum(nn.reshape(B, -1) - r_b[:, None], 0.0).ravel() / _SIGMA)
            out.append(self.pose_w * th[f])
        out.append(self._tail(p))
        return np.concatenate(out)

    def residuals(self, x):
        """(n_res,) the residuals, compiled: the reference's numbers to rounding (the tree walk's sums)."""
        from ._body_fit_numba import frame_residuals, tree_positions

        x = np.asarray(x, float)
        p, th = self._split(x)
        tree, F = self.tree, self.F
        pos, R = forward_kinematics(self.model, th, rotations=True)
        o = tree.offsets(p)
        r_b = tree.fast_radii(o)
        q = tree_positions(R, pos[:, 0], o, tree.parents)
        out = np.empty(self.n_res)
        frame = np.arange(F)
        frame_residuals(self.points, self.starts, frame, q, np.broadcast_to(r_b, (F, self.B)), self.bones,
                        self.ts, self.cov_w_arr, _SIGMA, self.row0[:F], out)
        for f in range(F):
            end = self.row0[f + 1]
            out[end - self.D:end] = self.pose_w * th[f]
        out[self.row0[F]:] = self._tail(p)
        self._last = (x.copy(), out.copy())
        return out

    # ----------------------------------------------------------------------------------------- Jacobian
    def steps(self, x):
        """(n,) scipy's 2-point steps at ``x`` (``_compute_absolute_step``, ``_adjust_scheme_to_bounds``)."""
        lb, ub = self.lo, self.hi
        sign = (x >= 0).astype(float) * 2 - 1
        h = np.finfo(np.float64).eps ** 0.5 * sign * np.maximum(1.0, np.abs(x))
        if np.all((lb == -np.inf) & (ub == np.inf)):
            return h
        h = h.copy()
        lower, upper = x - lb, ub - x
        xh = x + h
        violated = (xh < lb) | (xh > ub)
        fitting = np.abs(h) <= np.maximum(lower, upper)
        h[violated & fitting] *= -1
        forward = (upper >= lower) & ~fitting
        h[forward] = upper[forward]
        backward = (upper < lower) & ~fitting
        h[backward] = -lower[backward]
        return h

    @property
    def sparsity(self):
        """The pattern as the ``jac_sparsity`` (a lil matrix) the reference path gives ``least_squares``."""
        from scipy.sparse import lil_matrix

        sp = lil_matrix(self.mask.shape, dtype=int)
        r, c = np.nonzero(self.mask)
        sp[r, c] = 1
        return sp

    def layout(self):
        """``(rows, cols, indptr)``: the pattern's entries in csr order (row by row, columns ascending), the
        layout of the csr array scipy's ``_sparse_difference`` builds (its coordinate list summed into
        canonical form)."""
        if self._layout is None:
            rows, cols = np.nonzero(self.mask)
            indptr = np.concatenate([[0], np.cumsum(np.count_nonzero(self.mask, axis=1))])
            self._layout = (rows, cols.astype(np.int32), indptr.astype(np.int32))
        return self._layout

    def jacobian(self, x):
        """The csr (n_res, n) Jacobian at ``x``, the entries scipy's sparse 2-point differences give."""
        from scipy.sparse import csr_array

        from ._body_fit_numba import frame_residuals, tree_positions

        x = np.asarray(x, float)
        last_x, f0 = self._last
        if last_x is None or not np.array_equal(last_x, x):
            f0 = self.residuals(x)
        h = self.steps(x)
        dx = (x + h) - x
        P_, F, D, B = len(PARAMETERS), self.F, self.D, self.B
        tree, row0 = self.tree, self.row0
        p, th = self._split(x)
        n_res = self.n_res
        # the perturbed points: the bone parameters one at a time (every frame, the shared rotations) ...
        pos, R = forward_kinematics(self.model, th, rotations=True)
        xs = [x + h * (np.arange(len(x)) == k) for k in range(P_)]
        o_k = np.array([tree.offsets(xk[:P_]) for xk in xs])  # (P, J, 3)
        r_k = np.array([tree.fast_radii(o) for o in o_k])  # (P, B)
        q_bone = tree_positions(R, pos[:, 0], o_k, tree.parents, np.tile(np.arange(F), P_),
                                np.repeat(np.arange(P_), F))  # (P·F, J, 3)
        frames = [np.tile(np.arange(F), P_)]
        qs, rs = [q_bone], [np.repeat(r_k, F, axis=0)]
        # ... and, the poses free, every pose angle of every frame (its frame alone, the bones at p)
        poses_free = self.fixed is None
        if poses_free:
            th_k = np.repeat(th, D, axis=0)  # (F·D, D): frame f's pose with angle j moved, row f·D + j
            th_k[np.arange(F * D), np.tile(np.arange(D), F)] = (x + h)[P_:]
            pos_k, R_k = forward_kinematics(self.model, th_k, rotations=True)
            o = tree.offsets(p)
            qs.append(tree_positions(R_k, pos_k[:, 0], o, tree.parents))
            rs.append(np.broadcast_to(tree.fast_radii(o), (F * D, B)))
            frames.append(np.repeat(np.arange(F), D))
        frame = np.concatenate(frames)
        frame_rows = row0[1:F + 1] - row0[:F] - D  # points and coverage rows a frame
        size = frame_rows[frame]
        at = np.concatenate([[0], np.cumsum(size)[:-1]]).astype(np.int64)
        buf = np.empty(int(size.sum()))
        frame_residuals(self.points, self.starts, frame, np.concatenate(qs), np.concatenate(rs), self.bones,
                        self.ts, self.cov_w_arr, _SIGMA, at, buf)
        # the differences, column by column (a dense (n_res, n) array; the pattern picks its entries)
        DF = np.zeros((n_res, len(x)))
        for k in range(P_):
            col = np.empty(n_res)
            for f in range(F):
                n = k * F + f
                col[row0[f]:row0[f] + frame_rows[f]] = buf[at[n]:at[n] + frame_rows[f]]
                col[row0[f] + frame_rows[f]:row0[f + 1]] = self.pose_w * th[f]
            col[row0[F]:] = self._tail(xs[k][:P_])
            DF[:, k] = col - f0
        if poses_free:
            for f in range(F):
                r0, r1 = row0[f], row0[f] + frame_rows[f]
                for j in range(D):
                    n = P_ * F + f * D + j
                    c = P_ + f * D + j
                    DF[r0:r1, c] = buf[at[n]:at[n] + frame_rows[f]] - f0[r0:r1]
                    DF[r1:row0[f + 1], c] = self.pose_w * th_k[f * D + j] - f0[r1:row0[f + 1]]
        rows, cols, indptr = self.layout()
        return csr_array((DF[rows, cols] / dx[cols], cols.copy(), indptr.copy()), shape=(n_res, len(x)))
