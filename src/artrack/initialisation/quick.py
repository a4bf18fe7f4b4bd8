"""The quick start's pose search: a coarse grid of headings and arm configurations scored in one call, then
short refinements.

The global annealed search over all headings and every DoF (:func:`artrack.search.annealing.anneal` from
:func:`~artrack.search.annealing.draw_global`) spends most of its evaluations finding what the cloud's
geometry already says: where the person stands (the cluster's centre), how high the pelvis is (the leg
length above the ground) and which way the hips' line runs (:func:`artrack.search.annealing.torso_heading`).
What is left is cheap to enumerate: :func:`grid_poses` builds standing poses at ``H`` headings, each with
``C`` arm configurations (each arm hanging, held forward or bent across the body), and :func:`heading_scores`
scores all ``H · C`` of them in one batched call of the search score — the heading's curve. Each heading
hypothesis (the hips' line's two senses, or the curve's best and its half and quarter turns) is then refined
by :func:`refine_sense`: a local anneal of the root and trunk with the heading held, the per-limb restarts
(:func:`artrack.search.limbs.limb_restarts`, every limb from its canonical configurations in batched calls)
and a second local anneal.

Angles in radians (``pelvis.Ry`` = 0 faces +Z), positions in metres, canonical frame (+Y up); poses (N, D).
"""

from __future__ import annotations

import numpy as np

from ..core.skeleton import Skeleton
from ..search.annealing import local
from ..search.limbs import limb_restarts

__all__ = ["ARMS", "grid_poses", "heading_scores", "refine_sense", "parabola_peak"]

#: arm configurations of the grid, the left arm's angles (the right mirrors ``Rz`` and ``Ry``): hanging a
#: little away from the body, held forward, bent with the forearm across the body, and raised (waving)
ARMS = ({"shoulder.Rz": 0.15, "shoulder.Rx": 0.0, "shoulder.Ry": 0.0, "elbow.Rx": 0.0},
        {"shoulder.Rz": 0.0, "shoulder.Rx": -1.4, "shoulder.Ry": 0.0, "elbow.Rx": 0.0},
        {"shoulder.Rz": 0.2, "shoulder.Rx": -0.4, "shoulder.Ry": -0.8, "elbow.Rx": -1.57},
        {"shoulder.Rz": 0.3, "shoulder.Rx": -3.0, "shoulder.Ry": 0.0, "elbow.Rx": -0.5})


def grid_poses(model: Skeleton, centre_xz, root_y: float, headings) -> np.ndarray:
    """Standing poses at every heading with every pair of :data:`ARMS`: (H · C, D), C = len(ARMS)²,
    heading-major (pose ``h · C + c`` has heading ``headings[h]``).

    The root stands at ``centre_xz`` (x, z) and ``root_y`` (m), the trunk, neck and legs at rest.
    """
    headings = np.asarray(headings, float).reshape(-1)
    arms = []
    for left in ARMS:
        for right in ARMS:
            arms.append((left, right))
    X = np.zeros((len(headings), len(arms), model.n_dof))
    X[:, :, model.dof_index("pelvis.Tx")] = centre_xz[0]
    X[:, :, model.dof_index("pelvis.Tz")] = centre_xz[1]
    X[:, :, model.dof_index("pelvis.Ty")] = root_y
    X[:, :, model.dof_index("pelvis.Ry")] = headings[:, None]
    for c, (left, right) in enumerate(arms):
        for side, conf in (("l", left), ("r", right)):
            for name, v in conf.items():
                mirror = side == "r" and name.split(".")[1] in ("Rz", "Ry")
                X[:, c, model.dof_index(f"{side}_{name}")] = -v if mirror else v
    return model.clip(X.reshape(-1, model.n_dof))


def heading_scores(model: Skeleton, score, points, centre_xz, root_y: float, headings):
    """``(best (H,), poses (H, D))``: for every heading the best grid pose's search score and that pose,
    all :func:`grid_poses` scored in one call of ``score.log_likelihood``."""
    headings = np.asarray(headings, float).reshape(-1)
    X = grid_poses(model, centre_xz, root_y, headings)
    s = np.asarray(score.log_likelihood(X, points), float).reshape(len(headings), -1)
    j = np.argmax(s, axis=1)
    return s[np.arange(len(headings)), j], X.reshape(len(headings), -1, model.n_dof)[np.arange(len(headings)), j]


def refine_sense(model: Skeleton, score, points, theta, rng: np.random.Generator, *, n: int, layers: int,
                 restart_particles: int = 12, restart_layers: int = 3):
    """``(theta, score)``: ``theta`` refined with its heading held — a local anneal (``n`` particles,
    ``layers`` layers), the per-limb restarts, another local anneal."""
    held = np.ones(model.n_dof, bool)
    held[model.dof_index("pelvis.Ry")] = False
    t, _ = local(model, score, points, theta, rng, n=n, layers=layers, mask=held)
    t, _, _ = limb_restarts(model, score, points, t, rng, n=restart_particles, layers=restart_layers)
    return local(model, score, points, t, rng, n=n, layers=layers, mask=held)


def parabola_peak(x, y) -> float:
    """The argmax of ``y`` over the grid ``x`` (increasing), refined by the parabola through the best value
    and its two neighbours and kept between them; at an end of the grid, the end itself."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    i = int(np.argmax(y))
    if i == 0 or i == len(x) - 1:
        return float(x[i])
    x0, x1, x2 = x[i - 1], x[i], x[i + 1]
    y0, y1, y2 = y[i - 1], y[i], y[i + 1]
    den = (x0 - x1) * (x0 - x2) * (x1 - x2)
    a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / den
    b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / den
    if not a < 0:
        return float(x1)
    return float(np.clip(-b / (2 * a), 0.5 * (x0 + x1), 0.5 * (x1 + x2)))
