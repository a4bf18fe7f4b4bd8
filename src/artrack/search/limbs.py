"""Per-limb restarts of the start's pose search: every limb tried from a set of canonical configurations.

The annealed search of :mod:`artrack.search.annealing` draws a limb's angles
at random and keeps what the particles agree on; whether it finds an arm held
forward, raised or bent depends on the draw (the random seed). The limbs are
nearly independent given the torso (an arm's points say nothing about the
other arm), so each limb is searched on its own, from a fixed set of
configurations that spans what people do with their arms and legs — for an
arm: hanging, forward, sideways and raised, each straight and with the
elbow bent (the forearm turned in, forward or out); for a leg: straight,
stepping forward or back, turned out, each straight and with the knee bent.
Each configuration is refitted by a short anneal over that limb's DoFs only
(the rest of the pose held), scored by the search's score
(:class:`~artrack.search.annealing.SearchScore`) over one or several frames,
and the best is kept per limb — a search of ``Σ_limbs C_limb`` fits, not the
product. The configurations are deterministic, so what the search can reach
no longer depends on the seed.

Angles in radians, the left side's (the right side mirrors the abduction
``Rz`` and the twist ``Ry``); ``Rx`` < 0 swings a limb forward (+Z of the
body), the elbow flexes with ``Rx`` < 0 and the knee with ``Rx`` > 0 (the
built-in human's conventions, :func:`artrack.core.humans.default_human`).

Cost: with the defaults (24 arm and 12 leg configurations, ``n`` = 24
particles, ``layers`` = 4), ``2 · (24 + 12) · 24 · 4`` ≈ 7,000 evaluations of
the score a frame scored.
"""

from __future__ import annotations

import numpy as np

from ..core.skeleton import Skeleton

__all__ = ["LIMBS", "limb_configurations", "limb_restarts", "grouped_anneal"]

#: the limbs searched, each with its joints
LIMBS = {"left arm": ("l_shoulder", "l_elbow"), "right arm": ("r_shoulder", "r_elbow"),
         "left leg": ("l_hip", "l_knee"), "right leg": ("r_hip", "r_knee")}


def _arm_grid():
    out = []
    # the upper arm: hanging, forward, forward-up, raised, sideways, sideways-forward
    for rz, rx in ((0.0, 0.0), (0.0, -1.57), (0.0, -2.4), (0.3, -3.0), (1.57, 0.0), (1.2, -0.8)):
        out.append({"shoulder.Rz": rz, "shoulder.Rx": rx, "shoulder.Ry": 0.0, "elbow.Rx": 0.0})
        for ry in (-1.2, 0.0, 1.2):  # the forearm bent in, in the upper arm's swing plane, or out
            out.append({"shoulder.Rz": rz, "shoulder.Rx": rx, "shoulder.Ry": ry, "elbow.Rx": -1.57})
    return out


def _leg_grid():
    out = []
    for rz, rx in ((0.0, 0.0), (0.0, -0.8), (0.0, 0.4), (0.45, 0.0), (0.3, -1.4), (0.0, -1.6)):
        for knee in (0.0, 1.1):
            out.append({"hip.Rz": rz, "hip.Rx": rx, "hip.Ry": 0.0, "knee.Rx": knee})
    return out


_GRIDS = {"arm": _arm_grid(), "leg": _leg_grid()}


def limb_configurations(model: Skeleton, limb: str):
    """The canonical configurations of one limb: ``(dofs (M,), values (C, M))``, clipped into the joint limits.

    ``limb`` is a key of :data:`LIMBS`. Duplicates left by the clipping are removed.
    """
    side = "l" if limb.startswith("left") else "r"
    grid = _GRIDS["arm" if limb.endswith("arm") else "leg"]
    names = list(grid[0])
    dofs = np.array([model.dof_index(f"{side}_{n}") for n in names])
    sign = np.array([-1.0 if (side == "r" and n.split(".")[1] in ("Rz", "Ry")) else 1.0 for n in names])
    V = np.array([[c[n] for n in names] for c in grid]) * sign
    V = np.clip(V, model.lower[dofs], model.upper[dofs])
    _, keep = np.unique(np.round(V, 6), axis=0, return_index=True)
    return dofs, V[np.sort(keep)]


def limb_restarts(model: Skeleton, lik, clouds, theta, rng: np.random.Generator, *, n: int = 24, layers: int = 4,
                  limbs=tuple(LIMBS)):
    """Every limb of ``theta`` re-searched from its canonical configurations; ``(theta, score, report)``.

    ``clouds``: one cloud (K, 3) or a list of them (the same pose scored on each, summed: frames close in
    time, e.g. the first three of a track). For each limb in turn every configuration (and the current
    angles) is refitted by an anneal of ``n`` particles and ``layers`` layers over that limb's DoFs on the
    first cloud, and the configuration with the best summed score over ``clouds`` replaces the limb's
    angles. ``report`` gives, per limb, the index of the winner (-1: the current angles kept) and the gain.
    """
    if isinstance(clouds, np.ndarray):
        clouds = [clouds]
    clouds = list(clouds)
    theta = np.asarray(theta, float).copy()

    def total(X):
        return sum(lik.log_likelihood(X, P) for P in clouds)

    best = float(total(theta[None, :])[0])
    report = {}
    for limb in limbs:
        joints = LIMBS[limb]
        dofs, V = limb_configurations(model, limb)
        limb_dofs = model.joint_dofs(joints)
        mask = np.zeros(model.n_dof, bool)
        mask[limb_dofs] = True
        X = np.repeat(np.repeat(theta[None, None, :], len(V), axis=0), n, axis=1)  # (C, n, D)
        X[:, :, dofs] = V[:, None, :]
        X[:, 1:, limb_dofs] += 0.15 * rng.standard_normal((len(V), n - 1, len(limb_dofs)))
        fits = np.concatenate([theta[None, :], grouped_anneal(model, lik, clouds[0], X, rng, layers, mask)])
        s = total(fits)
        i = int(np.argmax(s))
        report[limb] = {"winner": i - 1, "gain": float(s[i] - s[0])}
        if s[i] > best:
            theta, best = fits[i], float(s[i])
    return theta, best, report



def grouped_anneal(model: Skeleton, lik, points, X, rng: np.random.Generator, layers: int, mask=None,
                   alpha: float = 0.5, noise_scale: float = 0.6, return_scores: bool = False, fast: bool = False):
    """G annealed particle filters side by side: ``X`` (G, n, D) -> the best pose of each group (G, D).

    The same layers as :func:`artrack.search.annealing.anneal` (β by the survival rate ``alpha``, systematic
    resampling, diffusion by ``noise_scale`` × the group's own spread, floored at 5 mm and 0.01 rad, only
    the ``mask`` DoFs moved), but every group weighs and resamples its own particles: a group is one start
    refitted, not a competitor. All G·n particles are scored in one call of ``lik.log_likelihood``.
    ``mask``: None (every DoF), (D,) bool (the same DoFs for every group) or (G, D) bool (its own for each).
    ``return_scores``: also return each best pose's log-likelihood (G,), as ``lik`` gave it, so that a caller
    need not weigh the winners again. ``fast``: the groups' weights and each layer's resampling and diffusion by the
    compiled kernels (:mod:`artrack.search._limbs_numba`: the same random draws, the numbers equal to rounding)
    instead of the NumPy form.
    """
    G, n, D = X.shape
    if mask is not None:
        mask = np.asarray(mask, dtype=float)
        if mask.shape not in ((D,), (G, D)):
            raise ValueError(f"mask must have shape ({D},) or ({G}, {D}), got {mask.shape}")
    moved = np.ones((G, D)) if mask is None else np.broadcast_to(mask.reshape(-1, D), (G, D))  # 1: the DoF moves
    lower = np.where(np.isfinite(model.lower), model.lower, -np.inf)
    upper = np.where(np.isfinite(model.upper), model.upper, np.inf)
    floor = np.where(model.dof_kind == 1, 0.005, 0.01)
    X = np.clip(np.asarray(X, float), lower, upper)
    best_l = np.full(G, -np.inf)
    best_t = X[:, 0].copy()
    for m in range(layers):
        ll = lik.log_likelihood(X.reshape(G * n, D), points).reshape(G, n)
        i = np.argmax(ll, axis=1)
        better = ll[np.arange(G), i] > best_l
        best_l[better] = ll[np.arange(G), i][better]
        best_t[better] = X[np.arange(G), i][better]
        if m == layers - 1:
            break
        W = _fast_group_weights(ll, alpha) if fast else _group_weights(ll, alpha)  # (G, n)
        u = rng.random((G, 1))[:, 0]  # systematic resampling, per group
        z = rng.standard_normal(X.shape)
        X = (_fast_move if fast else _move)(X, W, u, z, noise_scale, floor, moved, lower, upper)
    return (best_t, best_l) if return_scores else best_t


def _move(X, W, u, z, noise_scale, floor, mask, lower, upper):
    """One layer's move of :func:`grouped_anneal` (G, n, D): each group's particles ``X`` resampled
    systematically by ``W`` (G, n) at ``(u[g] + i) / n`` and moved by ``z`` (G, n, D) standard normal draws
    times ``max(noise_scale`` × the group's weighted spread``, floor)`` on the DoFs of ``mask`` (G, D), clipped
    into [lower, upper]."""
    G, n, _ = X.shape
    mean = np.einsum("gn,gnd->gd", W, X)
    sd = np.sqrt(np.maximum(np.einsum("gn,gnd->gd", W, (X - mean[:, None]) ** 2), 0.0))
    c = np.cumsum(W, axis=1)
    c[:, -1] = 1.0
    t = (u[:, None] + np.arange(n)[None, :]) / n
    idx = np.minimum(np.array([np.searchsorted(c[g], t[g]) for g in range(G)]), n - 1)
    Y = X[np.arange(G)[:, None], idx]
    step = z * np.maximum(noise_scale * sd, floor)[:, None, :]
    return np.clip(Y + step * mask[:, None, :], lower, upper)


def _fast_move(X, W, u, z, noise_scale, floor, mask, lower, upper):
    """:func:`_move` by the compiled kernel (:func:`artrack.search._limbs_numba.resample_diffuse`)."""
    from ._limbs_numba import resample_diffuse

    return resample_diffuse(np.ascontiguousarray(X, dtype=np.float64), W, np.ascontiguousarray(u, dtype=np.float64),
                            z, float(noise_scale), floor, np.ascontiguousarray(mask, dtype=np.float64), lower, upper)


def _group_weights(ll, alpha):
    """Per row of ``ll`` (G, n): normalised weights exp(β ll) with β such that ESS ≈ α n (bisection on log β).

    The batched form of :func:`artrack.search.annealing._weights_for_ess` (same bracket, same 40 steps).
    """
    G, n = ll.shape
    d = ll - ll.max(axis=1, keepdims=True)
    d = np.where(np.isfinite(d), d, -np.inf)
    lo, hi = np.full(G, -12.0), np.full(G, 6.0)

    def w_of(logb):
        w = np.exp(np.exp(logb)[:, None] * d)
        return w / w.sum(axis=1, keepdims=True)

    for _ in range(40):
        mid = 0.5 * (lo + hi)
        w = w_of(mid)
        ok = 1.0 / np.sum(w * w, axis=1) > alpha * n
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    return w_of(lo)


def _fast_group_weights(ll, alpha):
    """:func:`_group_weights` by the compiled kernel (:func:`artrack.search._limbs_numba.group_weights`)."""
    from ._limbs_numba import group_weights

    return group_weights(np.ascontiguousarray(ll, dtype=np.float64), float(alpha))
