"""A joint's angles as a rotation matrix and back, and moves that keep chosen bones' world rotations.

A joint's rotation DoFs turn about the coordinate axes of its frame, one after
the other (:mod:`artrack.core.kinematics`: the local rotation is the product of
the DoFs' axis-angle rotations in DoF order), so they are an intrinsic Euler
sequence ("YXZ" for a root that turns about the vertical first) with a sign
per axis. :func:`joint_rotation` and :func:`joint_angles` go between the
angles and the matrix; :func:`keep_world_rotations` uses them to undo, for
chosen joints, what a change of their ancestors did to their orientation in
the world — e.g. turn the pelvis while the legs keep pointing where they did.
"""

from __future__ import annotations

import numpy as np

from ..errors import ArgumentError, short
from .skeleton import ROTATION, Skeleton

__all__ = ["joint_axes", "joint_rotation", "joint_angles", "keep_world_rotations"]


def joint_axes(model: Skeleton, j: int) -> tuple[np.ndarray, str, np.ndarray]:
    """Joint ``j``'s rotation DoFs: (indices (k,), their intrinsic Euler sequence e.g. "XZY", signs (k,)).

    An :class:`ArgumentError` when a DoF turns about an axis that is not ±x, ±y or ±z.
    """
    idx = np.flatnonzero((np.asarray(model.dof_joint) == j) & (np.asarray(model.dof_kind) == ROTATION))
    axes = np.asarray(model.dof_axis, dtype=np.float64).reshape(-1, 3)[idx]
    k = np.argmax(np.abs(axes), axis=1)
    top = axes[np.arange(idx.size), k]
    if not np.all(np.abs(np.abs(top) - 1.0) <= 1e-8 + 1e-5):  # np.isclose's tolerances, at 1
        raise ArgumentError(f"joint {short(model.joint_names[j])} turns about an axis that is not x, y or z")
    return idx.astype(np.int64), "".join("XYZ"[i] for i in k), np.sign(top)


def joint_rotation(model: Skeleton, theta, j: int) -> np.ndarray:
    """Joint ``j``'s rotation against its parent's frame, (N, 3, 3), for ``theta`` (N, D) radians."""
    from scipy.spatial.transform import Rotation

    idx, seq, signs = joint_axes(model, j)
    theta = np.asarray(theta, dtype=np.float64)
    if idx.size == 0:
        return np.broadcast_to(np.eye(3), (len(theta), 3, 3)).copy()
    return Rotation.from_euler(seq, theta[:, idx] * signs).as_matrix()


def joint_angles(model: Skeleton, j: int, R, near) -> np.ndarray:
    """Joint ``j``'s angles (N, k) whose rotation is ``R`` (N, 3, 3), each moved by whole turns nearest
    ``near`` (N, k). Only a joint with three rotation DoFs can take any rotation: an
    :class:`ArgumentError` otherwise. At a gimbal lock scipy's valid set of angles is taken."""
    import warnings

    from scipy.spatial.transform import Rotation

    idx, seq, signs = joint_axes(model, j)
    if idx.size != 3:
        raise ArgumentError(f"joint {short(model.joint_names[j])} has {idx.size} rotation DoFs; only a ball joint "
                            "(3) can take any rotation")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        a = Rotation.from_matrix(np.asarray(R, dtype=np.float64)).as_euler(seq) * signs
    near = np.asarray(near, dtype=np.float64)
    return near + np.angle(np.exp(1j * (a - near)))


def keep_world_rotations(model: Skeleton, before, after, joints) -> np.ndarray:
    """``after`` (N, D) with each joint of ``joints`` (names; ball joints) turned back to the world rotation
    it has in ``before`` (N, D): e.g. ``after`` turns the pelvis and the limbs' first joints keep pointing
    where they did. The joints' positions still follow their (changed) ancestors; no joint of ``joints``
    may be an ancestor of another (an :class:`ArgumentError`). Not clipped into the box."""
    from .kinematics import forward_kinematics

    b, _ = model.check_theta(before)
    a, single = model.check_theta(after)
    if b.shape != a.shape:
        raise ArgumentError(f"before and after must be the same poses' angles, got {b.shape} and {a.shape}")
    ids = [model.index(n) for n in joints]
    for j in ids:
        p = model.parents[j]
        while p >= 0:
            if p in ids:
                raise ArgumentError(f"{short(model.joint_names[p])} is an ancestor of {short(model.joint_names[j])}: "
                                    "keep the world rotations of joints on separate branches")
            p = model.parents[p]
    _, R_before = forward_kinematics(model, b, rotations=True)
    _, R_after = forward_kinematics(model, a, rotations=True)
    out = a.copy()
    for j in ids:
        parent = model.parents[j]
        R_parent = np.broadcast_to(np.eye(3), (len(a), 3, 3)) if parent < 0 else R_after[:, parent]
        idx = joint_axes(model, j)[0]
        out[:, idx] = joint_angles(model, j, np.swapaxes(R_parent, 1, 2) @ R_before[:, j], a[:, idx])
    return out[0] if single else out
