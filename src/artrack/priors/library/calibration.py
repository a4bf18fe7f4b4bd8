"""Calibrating a library's priors: the spread they predict one frame ahead should be the data's.

A variance learned per coordinate is not the spread the prior puts on the
body: the angular prior sums every ancestor's variance along a chain (J Σ_θ Jᵀ,
so its feet move centimetres when the recorded ankles move a fraction of a
millimetre), and the projected prior's projection pulls the torso after wide
hand targets and shrinks the hands' own spread. Calibration fixes what the
prior actually does, measured by sampling it, on the TRAINING recordings only:

1. One-step data. ``frames`` random frames t (pooled over the clips, seeded)
   give the true previous pose θ_{t-1} — for the constant-velocity dynamics
   the prediction θ'_t = θ_{t-1} + ρ Δθ_{t-1} on the root — and the true next
   pose θ_t. The EMPIRICAL spread of end-effector l is
   rms_t ‖F_l(θ_t) − F_l(θ_{t-1})‖ (statures); the PREDICTED spread is the same
   rms over ``samples`` draws of the prior from θ_{t-1}.
2. Per-point correction (moment matching). Every point's std factor c is
   multiplied by empirical / predicted, four times (the projection couples the
   points, so one pass does not settle them). For the spatial priors c is per
   end-effector. For the angular prior c is per model point with DoFs and is
   matched at the end-effector those DoFs drive (the point itself for the root,
   else its first end-effector child: the spine at the neck, the shoulder at
   the elbow, the knee at the ankle ...), the proximal ones first; the
   end-effectors no DoF of their own drives (shoulders, hips) are left as the
   chain makes them, and their remaining mismatch is reported.
3. Global factor, by a proper scoring rule. Among g ∈ :data:`FACTORS` (on all
   stds at once), the one with the lowest mean ENERGY SCORE of the next true
   pose, ES = E‖X − y‖ − ½ E‖X − X'‖ over the prior's draws X, X' (y and X the
   stacked end-effectors, statures): the sample-based one-step predictive
   criterion — it rewards draws near the truth and penalises spread only as
   much as it fails to pay off, and needs no density (the projected prior has
   none in closed form).

   The pooled frame differences are heavy-tailed (a still body most of the
   time, a fast limb now and then), so this score's optimum lies below
   moment matching — on the shared clips near 0.5-0.6, under this grid's
   lowest value, which is what it then picks — and a filter that narrow
   falls behind fast limbs. :mod:`artrack.experiments.factor` chooses g by
   the criterion that is checked instead, tracking error at a reference
   particle count, leave-one-clip-out over the training recordings
   (``artrack learn --factor tracking``); it overwrites ``factor`` and records
   its own ``criterion``.

The result, ``{"factor": g, "points": {name: c}, "spread_ratio_before": {...},
"spread_ratio_after": {...}, "energy_score": {g: ES}}`` per prior and dynamics,
is stored in the library (``PriorLibrary.calibration``); spread ratios are
predicted / empirical per end-effector.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ...core.kinematics import forward_kinematics
from ..state.dynamics import DYNAMICS

__all__ = ["calibrate_library", "one_step_spread", "FACTORS", "ITERATIONS", "driven_end_effector"]

#: the global std factors tried
FACTORS = (0.8, 1.0, 1.25, 1.5, 2.0)
#: moment-matching passes
ITERATIONS = 4


def driven_end_effector(model, joint: int) -> int:
    """The end-effector (index into the model's points) that the DoFs of ``joint`` move first."""
    if model.parents[joint] < 0:
        return joint
    ee = set(model.end_effectors)
    stack = list(model.children[joint])
    while stack:
        j = stack.pop(0)
        if j in ee:
            return j
        stack.extend(model.children[j])
    return joint


def _one_step_frames(clips, dynamics: str, frames: int, rng: np.random.Generator):
    """Per clip: (clip, previous/centre poses (M, D), true next poses (M, D)) of randomly chosen frames."""
    pool = [(i, t) for i, c in enumerate(clips) for t in range(2, c.n_frames)]
    pick = rng.choice(len(pool), size=min(frames, len(pool)), replace=False)
    by_clip = {}
    for k in np.sort(pick):
        i, t = pool[k]
        by_clip.setdefault(i, []).append(t)
    out = []
    for i, ts in by_clip.items():
        c = clips[i]
        ts = np.asarray(ts)
        prev, nxt = c.theta[ts - 1], c.theta[ts]
        if dynamics == "constant-velocity":
            out.append((c, prev, c.theta[ts - 2], nxt))
        else:
            out.append((c, prev, None, nxt))
    return out


def _centres(lib, c, prev, prev2):
    if prev2 is None:
        return prev
    C = lib.velocity_dofs(c.model)
    rho = np.array([lib.velocity[c.model.dof_names[j]]["damping"] for j in C])
    th = prev.copy()
    th[:, C] += rho * (prev[:, C] - prev2[:, C])
    return c.model.clip(th)


def one_step_spread(lib, name: str, dynamics: str, data, samples: int, rng: np.random.Generator):
    """(empirical (L,), predicted (L,), mean energy score): rms one-frame spread per end-effector, statures."""
    L = None
    emp_sum = pred_sum = None
    n = 0
    es = []
    for c, prev, prev2, nxt in data:
        prior = lib.make_prior(name, c.model, dynamics=dynamics)
        centre = _centres(lib, c, prev, prev2)
        ee = list(c.model.end_effectors)
        F0 = forward_kinematics(c.model, centre)[:, ee] / c.stature            # (M, L, 3)
        Y = forward_kinematics(c.model, nxt)[:, ee] / c.stature
        M, L = F0.shape[:2]
        if prev2 is None:
            draws = prior.sample(np.repeat(centre, samples, axis=0), rng)
        else:  # the whole second-order step, from the true previous velocity (its noise included)
            C = prior.dofs
            v = np.repeat(prev[:, C] - prev2[:, C], samples, axis=0)
            draws = prior.sample_state(np.repeat(prev, samples, axis=0), v, rng)[0]
        X = forward_kinematics(c.model, draws)[:, ee].reshape(M, samples, L, 3) / c.stature
        if emp_sum is None:
            emp_sum, pred_sum = np.zeros(L), np.zeros(L)
        emp_sum += np.sum((Y - F0) ** 2, axis=(0, 2))
        pred_sum += np.sum(np.mean((X - F0[:, None]) ** 2, axis=1), axis=(0, 2))
        n += M
        flat, y = X.reshape(M, samples, -1), Y.reshape(M, 1, -1)
        near = np.linalg.norm(flat - y, axis=-1).mean(axis=1)
        pair = np.linalg.norm(flat[:, :, None] - flat[:, None], axis=-1).sum(axis=(1, 2)) / (samples * (samples - 1))
        es.append(near - 0.5 * pair)
    return np.sqrt(emp_sum / n), np.sqrt(pred_sum / n), float(np.mean(np.concatenate(es)))


def _with(lib, name, dynamics, factor, points):
    cal = {k: dict(v) for k, v in lib.calibration.items()}
    cal.setdefault(name, {})[dynamics] = {"factor": float(factor), "points": {k: float(v) for k, v in points.items()}}
    return replace(lib, calibration=cal)


def _calibrate_one(lib, clips, name, dynamics, data, samples, rng):
    model = clips[0].model
    enames = list(model.end_effector_names)
    if name == "angular":
        joints = sorted({int(j) for j in model.dof_joint})
        keys = {model.joint_names[j]: enames.index(model.joint_names[driven_end_effector(model, j)])
                for j in joints if model.joint_names[driven_end_effector(model, j)] in enames}
    else:
        keys = {n: i for i, n in enumerate(enames)}
    points = {k: 1.0 for k in keys}
    trial = _with(lib, name, dynamics, 1.0, points)
    emp, pred, _ = one_step_spread(trial, name, dynamics, data, samples, rng)
    before = {n: float(p / e) for n, p, e in zip(enames, pred, emp)}
    for _ in range(ITERATIONS):
        ratio = emp / np.maximum(pred, 1e-12)
        # damped update for the angular chains (a proximal joint also moves the distal points)
        power = 0.8 if name == "angular" else 1.0
        points = {k: float(np.clip(points[k] * ratio[i] ** power, 1e-3, 1e3)) for k, i in keys.items()}
        trial = _with(lib, name, dynamics, 1.0, points)
        emp, pred, _ = one_step_spread(trial, name, dynamics, data, samples, rng)
    after = {n: float(p / e) for n, p, e in zip(enames, pred, emp)}
    scores = {}
    for g in FACTORS:
        scores[g] = one_step_spread(_with(lib, name, dynamics, g, points), name, dynamics, data, samples, rng)[2]
    best = min(scores, key=scores.get)
    out = _with(lib, name, dynamics, best, points)
    out.calibration[name][dynamics].update({
        "criterion": "energy score of the next true pose (one step, training clips)",
        "energy_score": {str(g): float(s) for g, s in scores.items()},
        "spread_ratio_before": before, "spread_ratio_after": after})
    return out


def calibrate_library(lib, clips, names, *, seed: int = 0, frames: int = 240, samples: int = 8, progress=None):
    """``lib`` with the calibration of every prior in ``names`` fitted on ``clips`` (see the module docstring)."""
    rng = np.random.default_rng(seed)
    out = lib.uncalibrated()
    for dynamics in DYNAMICS:
        data = _one_step_frames(clips, dynamics, frames, rng)
        for name in names:
            if progress is not None:
                progress(f"calibrating {name} ({dynamics})")
            out = _calibrate_one(out, clips, name, dynamics, data, samples, rng)
    return out
