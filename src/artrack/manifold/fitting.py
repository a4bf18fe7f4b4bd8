"""Angles of a recording: the tracking skeleton fitted to recorded end-effector positions.

The angular prior learns its variances from frame-to-frame changes of the
tracking skeleton's angles, but a recording gives the angles of *its own*
skeleton (more joints, other axes, other rest pose). :func:`fit_angles`
turns the recorded positions of the model's end-effectors into tracking-model
angles frame by frame with the same projection the projected prior uses
(:func:`artrack.manifold.projection.project`), each frame warm-started from the
previous one so the angles stay continuous (no 2π jumps of the unbounded
yaw, no flips between equivalent solutions).

Frame 0 has no predecessor: the root translation is set to the recorded
pelvis and the root orientation to the rotation that best maps the model's
rest pelvis, hips, neck and shoulders onto the recorded ones (Kabsch), the
remaining angles start at 0 clipped into the box, and the projection is
solved with a tight tolerance and many iterations.

The mean fit residual says how well the tracking model can represent the
recording: bone lengths are medians and the girdles rigid, so a few
millimetres are expected; centimetres mean a joint limit or a missing DoF.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.humans import ground_truth_positions
from ..io.bvh import Motion
from ..core.kinematics import end_effector_positions, forward_kinematics
from .projection import project
from ..core.skeleton import ROTATION, Skeleton
from ..errors import ArgumentError

__all__ = ["FitResult", "fit_angles", "model_for", "root_orientation"]


@dataclass(frozen=True)
class FitResult:
    """Tracking-model angles of a recording.

    Attributes
    ----------
    theta : (T, D) fitted angles (radians; root translation in metres)
    residual_m : float, mean over frames and end-effectors of ‖F_l(θ_t) − recorded_l‖, metres
    frame_residual_m : (T,) that mean per frame, metres
    end_effector_residual_m : (L,) mean over frames per end-effector, metres
    objective : (T,) final ‖x_t − F(θ_t)‖² per frame, m²
    iterations : (T,) solver iterations per frame
    model : the tracking skeleton the angles belong to
    """

    theta: np.ndarray
    residual_m: float
    frame_residual_m: np.ndarray
    end_effector_residual_m: np.ndarray
    objective: np.ndarray
    iterations: np.ndarray
    model: Skeleton


def model_for(motion: Motion) -> Skeleton:
    """The tracking skeleton of a recording; a motion already on a tracking model uses it directly."""
    from ..core.humans import tracking_skeleton

    sk = motion.skeleton
    if sk.ground_truth is not None and tuple(sk.ground_truth) == tuple(sk.joint_names):
        return sk
    return tracking_skeleton(motion)


def _yxz_angles(R: np.ndarray) -> tuple[float, float, float]:
    """(yaw, pitch, roll) with R = R_y(yaw) R_x(pitch) R_z(roll), the root's intrinsic YXZ order."""
    pitch = float(np.arcsin(np.clip(-R[1, 2], -1.0, 1.0)))
    yaw = float(np.arctan2(R[0, 2], R[2, 2]))
    roll = float(np.arctan2(R[1, 0], R[1, 1]))
    return yaw, pitch, roll


def root_orientation(model: Skeleton, points: np.ndarray) -> np.ndarray:
    """Root pose (D,) whose pelvis, hips, neck and shoulders best match ``points`` (J_model, 3).

    Kabsch: the rotation minimising Σ ‖R p_rest + t − p_recorded‖² over those points, with the
    translation pinned to the recorded pelvis; other DoFs 0 (clipped into the box).
    """
    names = [n for n in ("pelvis", "l_hip", "r_hip", "neck", "l_shoulder", "r_shoulder")
             if n in model.joint_names]
    idx = [model.index(n) for n in names]
    theta = model.zero_pose()
    rest = forward_kinematics(model, theta)[idx]
    rec = np.asarray(points)[idx]
    P = rest - rest[0]
    Q = rec - rec[0]
    U, _, Vt = np.linalg.svd(Q.T @ P)
    S = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))])
    R = U @ S @ Vt
    dof = {n: i for i, n in enumerate(model.dof_names)}
    root = model.joint_names[0]
    for ax, v in zip("xyz", rec[0]):
        if f"{root}.T{ax}" in dof:
            theta[dof[f"{root}.T{ax}"]] = v
    for name, v in zip(("Ry", "Rx", "Rz"), _yxz_angles(R)):
        if f"{root}.{name}" in dof:
            theta[dof[f"{root}.{name}"]] = v
    return np.clip(theta, model.lower, model.upper)


def _first_frame(model, points0, x0, n_starts, max_iter, gtol, ftol, seed):
    """Frame 0: many starts, since one start at the rest pose can end in a poor local minimum
    (a punch's guard, far from arms hanging down). Returns the best one's projection result."""
    if int(n_starts) < 1:
        raise ArgumentError(f"n_starts must be >= 1, got {n_starts}")
    base = root_orientation(model, points0)
    starts = np.repeat(base[None], int(n_starts), axis=0)
    rng = np.random.default_rng(seed)
    root = model.dof_joint == 0
    finite = np.isfinite(model.lower) & np.isfinite(model.upper) & ~root
    lo, hi = model.lower[finite], model.upper[finite]
    starts[1:, finite] = lo + (hi - lo) * rng.random((int(n_starts) - 1, int(finite.sum())))
    xs = np.repeat(x0[None], int(n_starts), axis=0)
    res = project(model, xs, starts, "lm", max_iter=max_iter, gtol=gtol, ftol=ftol)
    # A straight limb's twist is free, so many starts fit frame 0 equally well; of the (near-)best
    # fits take the one nearest the neutral start, whose twists are neutral too and leave the
    # following frames room inside the limits.
    best = res.objective.min()
    near = np.flatnonzero(res.objective <= best + max(1e-8, 1e-3 * best))
    k = int(near[np.argmin(np.linalg.norm((res.theta[near] - base)[:, finite], axis=1))])
    return type(res)(res.theta[k:k + 1], res.objective[k:k + 1], res.iterations[k:k + 1],
                     res.converged[k:k + 1])


def fit_angles(motion: Motion, model: Skeleton | None = None, *, max_iter: int = 100,
               first_max_iter: int = 2000, gtol: float = 1e-12, ftol: float = 1e-14,
               n_starts: int = 64, seed: int = 0, max_jump: float = 1.0,
               continuity_tolerance_m: float = 0.003) -> FitResult:
    """Tracking-skeleton angles for every frame of a recorded motion.

    Parameters
    ----------
    motion : the recording (its ``positions()`` are the ground truth)
    model : the tracking skeleton (default :func:`model_for` ``(motion)``); needs ``ground_truth``
    max_iter, first_max_iter : projection iterations per frame, and for frame 0
    gtol, ftol : the projection's tolerances (see :mod:`artrack.manifold.projection`)
    n_starts : starting poses tried for frame 0 (the Kabsch root pose with the limbs at 0, and
        ``n_starts - 1`` with the limbs drawn uniformly in their limits); the best fit wins
    seed : seed of those random starts (the fit is deterministic)
    max_jump : radians; an angle changing more than this between frames is
        refitted with continuity (see the code), which removes twist flips
    continuity_tolerance_m : how much worse (RMS per end-effector, metres) the
        continuous refit may be and still be preferred

    Returns
    -------
    :class:`FitResult`
    """
    if not isinstance(motion, Motion):
        raise TypeError(f"motion must be a Motion, got {type(motion).__name__}")
    if model is None:
        model = model_for(motion)
    if int(max_iter) < 1 or int(first_max_iter) < 1:
        raise ArgumentError(f"max_iter and first_max_iter must be >= 1, got {max_iter}, {first_max_iter}")
    points = ground_truth_positions(motion, model)  # (T, J, 3)
    x = np.ascontiguousarray(points[:, model.end_effectors])  # (T, L, 3)
    if not np.all(np.isfinite(x)):
        raise ArgumentError("the recording's positions contain non-finite values")
    T, D = len(x), model.n_dof
    theta = np.empty((T, D))
    obj = np.empty(T)
    its = np.empty(T, dtype=np.int64)
    first = _first_frame(model, points[0], x[0], n_starts, first_max_iter, gtol, ftol, seed)
    theta[0], obj[0], its[0] = first.theta[0], first.objective[0], first.iterations[0]
    prev = first.theta
    rotation = model.dof_kind == ROTATION
    L = model.n_end_effectors
    for t in range(1, T):
        res = project(model, x[t:t + 1], prev, "lm", max_iter=max_iter, gtol=gtol, ftol=ftol)
        # Continuity: an angle that leaps (a shoulder twist flipping by ~π as the
        # arm passes through straight, where the twist is unobservable) is
        # refitted with that angle kept within max_jump/2 of its last value,
        # and the continuous fit wins unless it is clearly worse (by more than
        # continuity_tolerance_m per end-effector, RMS).
        jumped = rotation & (np.abs(res.theta[0] - prev[0]) > max_jump)
        if jumped.any():
            lo, hi = model.lower.copy(), model.upper.copy()
            lo[jumped] = np.maximum(lo[jumped], prev[0, jumped] - max_jump / 2)
            hi[jumped] = np.minimum(hi[jumped], prev[0, jumped] + max_jump / 2)
            alt = project(model.with_limits(lo, hi), x[t:t + 1], prev, "lm", max_iter=max_iter, gtol=gtol,
                          ftol=ftol)
            if alt.objective[0] <= res.objective[0] + L * continuity_tolerance_m ** 2:
                res = alt
        theta[t], obj[t], its[t] = res.theta[0], res.objective[0], res.iterations[0]
        prev = res.theta
    F = end_effector_positions(model, theta)
    dist = np.linalg.norm(F - x, axis=-1)  # (T, L)
    return FitResult(theta=theta, residual_m=float(dist.mean()), frame_residual_m=dist.mean(axis=1),
                     end_effector_residual_m=dist.mean(axis=0), objective=obj, iterations=its, model=model)
