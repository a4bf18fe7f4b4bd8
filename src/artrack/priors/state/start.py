"""The first velocity of a second-order prior, from the first two point clouds (two-point differencing).

A second-order prior (:class:`~.dynamics.ConstantVelocityPrior`) draws its
particles' first velocities from the library's stationary spread
(``init_state``): zero mean, s ≈ 2 cm a frame for the root at 30 Hz, the
spread of recordings that are mostly of people standing. A subject who is
already running when the track starts (8–9 cm a frame) is then 4 s away; the
velocity's own noise (a few mm a frame per frame) needs 15–20 frames to catch
up, and the estimate trails the body meanwhile (on the shared run:
docs/priors-library.md).

The data say how fast the subject moves from the start. As in the two-point
differencing initialisation of target tracking (Bar-Shalom, Li & Kirubarajan,
*Estimation with Applications to Tracking and Navigation*, 2001, Sec. 5.5.3),
the displacement of the body's cloud between the first two frames measures the
root's velocity, horizontally (the up axis is left alone: crouching and the
gait move the cloud's height, not the person):

    d = m(Z_1) − m(Z_0)                  m: the per-axis trimmed mean (TRIM per side) of a cloud (K, 3)
    r² = Var(Z_0)/K_0 + Var(Z_1)/K_1    the sampling variance of that difference, per axis

and each particle's velocity v ~ N(0, s²) (drawn by ``init_state``) on a root
translation DoF of axis a becomes a draw of the Gaussian posterior given
the measurement a·d with variance a·r² (a linear-Gaussian update, g the gain):

    g = s² / (s² + a·r²),   v ← g (a·d) + √(1 − g) v      ~  N(g a·d, (1 − g) s²)

Where the clouds are sparse or noisy (r ≫ s: a far camera, 120 Hz frames that
move less than the noise) the gain is small and the library's spread stays;
where the motion is clear (a runner, whose cloud moves many times its
sampling noise between two frames) the particles start at the runner's speed.
A standing person's clouds move by their sampling noise only, which the gain
weighs against s. The pose is not moved: the velocity acts from the first step
on.

Only the root's horizontal translation DoFs are started this way; the heading
and the limbs' velocities (``velocity="legs"`` libraries) keep their draws.
:func:`start_velocity` understands every second-order prior of this package
(constant-velocity, per-limb, mixture) through its velocity model.
"""

from __future__ import annotations

import numpy as np

from ...core.skeleton import TRANSLATION
from ...errors import ArgumentError

__all__ = ["cloud_step", "start_velocity", "velocity_model", "TRIM"]

#: share of the points trimmed on each side, per axis, before a cloud's mean: stray points (stereo
#: outliers, a patch of floor) move the mean of a 300-1000-point cloud by centimetres, the body does not
TRIM = 0.05


def _trimmed(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-axis trimmed mean (3,) and the variance of the kept values (3,) of a cloud (K, 3)."""
    lo, hi = np.quantile(points, [TRIM, 1.0 - TRIM], axis=0)
    mean, var = np.empty(3), np.empty(3)
    for a in range(3):
        x = points[:, a]
        x = x[(x >= lo[a]) & (x <= hi[a])]
        mean[a] = x.mean()
        var[a] = x.var()
    return mean, var


def cloud_step(points0, points1, min_points: int = 10) -> tuple[np.ndarray, np.ndarray] | None:
    """``(d (3,), r² (3,))``: the cloud's displacement from ``points0`` to ``points1`` (K, 3) metres and
    its sampling variance per axis (see the module docstring); None when either cloud has fewer than
    ``min_points`` finite points."""
    clouds = []
    for p in (points0, points1):
        p = np.asarray(p, dtype=np.float64).reshape(-1, 3) if np.size(p) else np.zeros((0, 3))
        p = p[np.all(np.isfinite(p), axis=1)]
        if len(p) < min_points:
            return None
        clouds.append(p)
    (m0, v0), (m1, v1) = (_trimmed(p) for p in clouds)
    return m1 - m0, v0 / len(clouds[0]) + v1 / len(clouds[1])


def velocity_model(prior):
    """The :class:`~.dynamics.ConstantVelocityPrior` whose velocities occupy the first columns of
    ``prior``'s state, or None for a first-order prior. For a mixture: a list, one per component."""
    from .dynamics import ConstantVelocityPrior

    if isinstance(prior, ConstantVelocityPrior):
        return prior
    if hasattr(prior, "components"):  # MixturePrior: the components' own states come first
        models = [velocity_model(c) for c in prior.components]
        return None if all(m is None for m in models) else models
    if hasattr(prior, "n_velocity"):  # LimbScalePrior: its velocity model's columns come first
        return prior.velocity
    return None


def root_translations(cv) -> list:
    """``[(j, axis)]``: the velocity columns ``j`` of ``cv`` that translate the root, with their (3,) axes."""
    model = cv.skeleton
    root = int(np.flatnonzero(np.asarray(model.parents) < 0)[0])
    return [(j, np.asarray(model.dof_axis[dof], dtype=np.float64)) for j, dof in enumerate(cv.dofs)
            if model.dof_joint[dof] == root and model.dof_kind[dof] == TRANSLATION]


def _update(cv, v: np.ndarray, d: np.ndarray, r2: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Posterior draws (n, |C|) of ``cv``'s velocities ``v`` given the displacement ``d`` (variance ``r2``)."""
    out = np.array(v, dtype=np.float64, copy=True)
    for j, a in root_translations(cv):
        if abs(a @ up) > 1e-6:  # the up axis: left to the library's draw
            continue
        s2 = float(cv.spread[j]) ** 2
        if s2 <= 0:
            continue
        g = s2 / (s2 + float(np.abs(a) ** 2 @ r2))
        out[:, j] = g * float(a @ d) + np.sqrt(1.0 - g) * out[:, j]
    return out


def start_velocity(prior, state, points0, points1, up=(0.0, 1.0, 0.0)):
    """``state`` (N, S) of ``prior`` (from its ``init_state``) with the root's horizontal velocities
    drawn given the clouds' displacement from ``points0`` to ``points1`` (see the module docstring).

    Returns the state unchanged (a copy) for a first-order prior (``state`` None gives None), or when a
    cloud is too sparse to measure.
    """
    if state is None:
        return None
    state = np.array(state, dtype=np.float64, copy=True)
    if state.ndim != 2:
        raise ArgumentError(f"state must have shape (N, S), got {state.shape}")
    cv = velocity_model(prior)
    step = cloud_step(points0, points1)
    if cv is None or step is None:
        return state
    d, r2 = step
    up = np.asarray(up, dtype=np.float64)
    if isinstance(cv, list):  # a mixture: each particle by its own component's velocity model
        labels = prior.labels(state)
        for k, m in enumerate(cv):
            idx = np.flatnonzero(labels == k)
            if m is not None and idx.size:
                state[np.ix_(idx, np.arange(m.state_dim))] = _update(m, state[idx, :m.state_dim], d, r2, up)
        return state
    state[:, :cv.state_dim] = _update(cv, state[:, :cv.state_dim], d, r2, up)
    return state
