"""Body parts cannot overlap: the start's search charges a limb lying inside another part.

A model of cylinders never fits a real body exactly: a head, a chest or a
shoulder that is larger (or placed otherwise) than the model's leaves points
just outside the model's skin. With one camera the pose search of
:mod:`artrack.search.annealing` can then explain those points with a limb: an
arm folded onto the face or laid along the chest explains the head's or the
chest's surplus points, while the arm's own points (an arm hanging beside the
body, partly hidden by it) are few and the torso explains them nearly as well.
On a simulated stranger an arm folded onto the face, its forearm's axis inside
the head's skin, scored as well as the true hanging arm, and better on later
frames (docs/strangers.md). A real arm cannot be there — the head is in the way.

This term charges that. The model's parts are solids (cylinders of the
skin radii), and two solids cannot share space. For each ``mover`` bone (the
upper arms, forearms, thighs and shanks) and each ``other`` part it could
enter (an arm: the torso, the head and the other arm; a leg: the other leg),
``S`` samples on the mover's axis (the search score's,
:class:`~artrack.search.annealing.SearchScore`) are measured against the
other's axis segment: the two solids overlap there by ``p = r_o + r_m − d``
(``d`` the sample's distance to the segment, ``r_o`` and ``r_m`` the two skin
radii). Only overlap beyond the rest pose's is charged, ``max(p − p_rest, 0)``
(``p_rest`` ≥ 0 the same sample's overlap in the rest pose, where the arms hang
and the legs stand apart: a model whose girdle puts an upper arm's root
against the torso is not charged for its own proportions), like an uncovered
sample: ``min(max(p − p_rest, 0), τ)² / (2σ_o²)``. Limbs that only touch (an
arm hanging beside the body, crossed in front of the chest, hands together)
cost nothing.

Why the two radii and not the other's alone (a mover's axis inside the other's
skin): on the case above, with the other's radius alone the per-limb restarts
(:func:`artrack.search.limbs.limb_restarts`) still put the forearm against the
face, its axis on the head's skin; with the two radii the hanging arm won
(docs/strangers.md).

Shapes: positions (N, J, 3) metres; charges (N,).
"""

from __future__ import annotations

import numpy as np

from ..core.kinematics import forward_kinematics
from ..core.skeleton import Skeleton
from ..errors import ArgumentError

__all__ = ["overlap_pairs", "Overlap"]

# bones named by their child joint
_ARMS = {"l": ("l_elbow", "l_wrist"), "r": ("r_elbow", "r_wrist")}
_LEGS = {"l": ("l_knee", "l_ankle"), "r": ("r_knee", "r_ankle")}
_TRUNK = ("neck", "head")  # the torso (pelvis -> neck) and the head (neck -> head)


def overlap_pairs(model: Skeleton) -> tuple[np.ndarray, np.ndarray]:
    """``(movers (P,), others (P,))``: the bone index pairs the overlap term checks.

    Each arm bone against the torso, the head and the other arm's bones; each leg bone against the other
    leg's bones. Bones are found by their child joint's name (a model without those names has fewer pairs).
    """
    child = {model.joint_names[int(c)]: i for i, c in enumerate(model.bones[:, 1])}

    def bones(names):
        return [child[n] for n in names if n in child]

    pairs = []
    for side, other in (("l", "r"), ("r", "l")):
        for mv in bones(_ARMS[side]):
            pairs += [(mv, o) for o in bones(_TRUNK) + bones(_ARMS[other])]
        for mv in bones(_LEGS[side]):
            pairs += [(mv, o) for o in bones(_LEGS[other])]
    if not pairs:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    P = np.array(pairs, np.int64)
    return P[:, 0], P[:, 1]


class Overlap:
    """The overlap charge of poses (see the module docstring): ``charge(positions)`` -> (N,).

    :meth:`depth` and :meth:`charge` are compiled (:mod:`artrack.search._overlap_numba`, serial);
    :meth:`depth_reference` and :meth:`charge_reference` are their plain NumPy forms, equal to rounding.
    """

    def __init__(self, model: Skeleton, t, sigma: float, tau: float):
        self.model = model
        self.movers, self.others = overlap_pairs(model)
        self.t = np.asarray(t, float)
        self.sigma, self.tau = float(sigma), float(tau)
        self._bones = np.ascontiguousarray(model.bones, np.int64)
        self._r = np.ascontiguousarray(model.radii[self.others] + model.radii[self.movers], np.float64)
        rest = forward_kinematics(model, model.zero_pose()[None, :])
        self.rest_depth = np.maximum(self.depth_reference(rest)[0], 0.0)  # (P, S)

    def depth_reference(self, positions) -> np.ndarray:
        """(N, P, S): by how much (m) the two solids overlap at each mover sample (< 0: apart); NumPy."""
        pos = np.asarray(positions, float)
        b = self.model.bones
        if len(self.movers) == 0:
            return np.zeros((len(pos), 0, len(self.t)))
        a, e = pos[:, b[self.movers, 0]], pos[:, b[self.movers, 1]]  # (N, P, 3)
        X = a[:, :, None, :] + self.t[None, None, :, None] * (e - a)[:, :, None, :]  # (N, P, S, 3)
        A, E = pos[:, b[self.others, 0]], pos[:, b[self.others, 1]]
        u = E - A
        uu = np.maximum(np.einsum("npk,npk->np", u, u), 1e-12)
        w = X - A[:, :, None, :]
        s = np.clip(np.einsum("npsk,npk->nps", w, u) / uu[:, :, None], 0.0, 1.0)
        d = np.linalg.norm(w - s[..., None] * u[:, :, None, :], axis=-1)
        r = self.model.radii[self.others] + self.model.radii[self.movers]
        return r[None, :, None] - d

    def charge_reference(self, positions) -> np.ndarray:
        """(N,): Σ over pairs and samples of ``min(max(p − p_rest, 0), τ)² / (2σ²)``; NumPy."""
        p = np.maximum(self.depth_reference(positions) - self.rest_depth[None], 0.0)
        return (np.minimum(p, self.tau) ** 2).sum(axis=(1, 2)) / (2 * self.sigma ** 2)

    def _positions(self, positions):
        pos = np.ascontiguousarray(positions, np.float64)
        if pos.ndim != 3 or pos.shape[1:] != (self.model.n_joints, 3):
            raise ArgumentError(f"positions must be (N, {self.model.n_joints}, 3), got shape {pos.shape}")
        return pos

    def depth(self, positions) -> np.ndarray:
        """(N, P, S): by how much (m) the two solids overlap at each mover sample (< 0: apart)."""
        from ._overlap_numba import overlap_depth

        return overlap_depth(self._positions(positions), self._bones, self.movers, self.others, self._r, self.t)

    def charge(self, positions) -> np.ndarray:
        """(N,): Σ over pairs and samples of ``min(max(p − p_rest, 0), τ)² / (2σ²)``."""
        from ._overlap_numba import overlap_charge

        return overlap_charge(self._positions(positions), self._bones, self.movers, self.others, self._r, self.t,
                              np.ascontiguousarray(self.rest_depth), self.tau, self.sigma)
