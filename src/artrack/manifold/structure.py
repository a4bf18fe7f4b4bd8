"""The flat arrays the projection kernels need (parents, offsets, joint types, each end-effector's DoFs),
built once a skeleton and cached on it."""

from __future__ import annotations

import numpy as np

from ..core.kinematics import _structure as fk_structure
from ..core.skeleton import Skeleton

__all__ = ["_structure"]


def _structure(skeleton: Skeleton):
    """Flat arrays the kernels need (cached on the skeleton)."""
    cache = skeleton._cache
    if "projection_structure" not in cache:
        parents, offsets, starts, stops, kind, axis, dof_joint, _, _, _ = fk_structure(skeleton)
        ee = np.ascontiguousarray(skeleton.end_effectors, dtype=np.int64)
        moves = skeleton.dof_moves  # (D, J)
        lists = [np.flatnonzero(moves[:, i]) for i in ee]
        ee_ptr = np.zeros(len(ee) + 1, dtype=np.int64)
        ee_ptr[1:] = np.cumsum([len(a) for a in lists])
        ee_dofs = (np.concatenate(lists) if lists else np.zeros(0)).astype(np.int64)
        kmax = max([len(a) for a in lists] + [1])
        cache["projection_structure"] = (parents, offsets, starts, stops, kind, axis, dof_joint,
                                         ee, ee_ptr, ee_dofs, kmax)
    return cache["projection_structure"]
