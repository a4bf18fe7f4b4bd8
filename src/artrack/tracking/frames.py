"""The frame a run's outputs are given in: the input's own, or the tracker's canonical one.

The tracker works in a canonical frame whose +Y is up (the tracking model's
convention; :func:`artrack.initialisation.person.up_rotation`). Clouds given in
another frame — a camera's own (x right, y down, z forward, as the RealSense
and Kinect SDKs give them: up is −Y), a Z-up world — are turned into it by the
start (:func:`artrack.tracking.points.track_points`), and the run is turned
back before it is written, so that every output (positions, truth, points,
camera centre, the angles' root and the BVH made from them) is in the frame of
the input. ``frame="canonical"`` keeps the tracker's frame instead.

Either way the run records the transform beside it: ``to_canonical`` (4, 4),
the homogeneous matrix with ``p_canonical = to_canonical @ [p_input, 1]``
(a rotation: its translation is zero), in ``metrics.json``
(``metrics["coordinates"]``) and in ``estimate.npz``. A BVH clip and clouds
tracked from a BVH start (``--init``) are tracked in their own frame: the
transform is the identity.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..core.euler import joint_angles, joint_rotation
from ..core.kinematics import forward_kinematics
from ..errors import ArgumentError, short

__all__ = ["FRAMES", "check_frame", "homogeneous", "coordinates", "turn_poses", "in_frame"]

#: where a run's outputs are: the input's frame (the default) or the tracker's canonical +Y-up one
FRAMES = ("input", "canonical")


def check_frame(frame) -> str:
    """``frame`` when it is one of :data:`FRAMES`, else an :class:`ArgumentError` naming ``--frame``."""
    if frame not in FRAMES:
        raise ArgumentError(f"frame (--frame) must be one of {', '.join(FRAMES)}, got {short(frame)}")
    return frame


def homogeneous(rotation) -> np.ndarray:
    """(4, 4): the rotation (3, 3) as a homogeneous transform with no translation."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(rotation, float).reshape(3, 3)
    return T


def coordinates(frame: str, rotation=None) -> dict:
    """``metrics["coordinates"]``: the outputs' ``frame`` and ``to_canonical`` (4×4 nested lists, input →
    canonical, from ``rotation`` (3, 3); None: the identity, the input is already canonical)."""
    T = homogeneous(np.eye(3) if rotation is None else rotation)
    return {"frame": check_frame(frame), "to_canonical": [[float(v) for v in row] for row in T],
            "canonical": "+Y up, metres (the tracking model's frame)"}


def turn_poses(model, theta, rotation) -> np.ndarray:
    """The poses ``theta`` (T, D) with the whole body turned by ``rotation`` (3, 3) about the world origin:
    ``forward_kinematics(model, turned) == forward_kinematics(model, theta) @ rotation.T``.

    Only the root changes (its translation and its rotation: a root joint with three rotation DoFs); its
    angles are moved by whole turns nearest the given ones and are not clipped into the model's box (an
    upside-down root leaves it). A model whose root cannot take any rotation raises :class:`ArgumentError`.
    """
    from ..core.skeleton import TRANSLATION

    M = np.asarray(rotation, float).reshape(3, 3)
    theta = np.atleast_2d(np.asarray(theta, float))
    if np.allclose(M, np.eye(3)):
        return theta.copy()
    out = theta.copy()
    R0 = joint_rotation(model, theta, 0)
    rot = [n for n in range(model.n_dof) if model.dof_joint[n] == 0 and model.dof_kind[n] != TRANSLATION]
    out[:, rot] = joint_angles(model, 0, M @ R0, theta[:, rot])
    tr = [n for n in range(model.n_dof) if model.dof_joint[n] == 0 and model.dof_kind[n] == TRANSLATION]
    if tr:  # the root's position: turned about the origin (the root's offset turns with it)
        p = forward_kinematics(model, theta)[:, 0]
        q = forward_kinematics(model, out)[:, 0]
        out[:, tr] += ((p @ M.T - q) @ np.stack([np.asarray(model.dof_axis[n], float) for n in tr]).T)
    return out


def in_frame(result, clip, rotation, frame: str):
    """``(result, clip)`` of a run tracked in the canonical frame (``p_canonical = rotation @ p_input``), in
    ``frame``: "canonical" as they are, "input" turned back by ``rotation.T`` — positions, truth, angles,
    points, camera centre; the error and fit measures do not change (a rotation keeps distances). Either way
    ``result.metrics["coordinates"]`` records the frame and ``to_canonical`` (:func:`coordinates`)."""
    R = np.asarray(rotation, float).reshape(3, 3)
    metrics = dict(result.metrics)
    metrics["coordinates"] = coordinates(check_frame(frame), R)
    if frame == "canonical" or np.allclose(R, np.eye(3)):
        return replace(result, metrics=metrics), clip
    back = R.T  # canonical -> input, as a rotation acting on column vectors

    def turn(a):
        return None if a is None else np.asarray(a, float) @ R  # rows: (R.T @ p).T = p.T @ R

    result = replace(result, metrics=metrics, positions=turn(result.positions), truth=turn(result.truth),
                     theta=turn_poses(clip.model, result.theta, back))
    clip = replace(clip, points=[turn(p) for p in clip.points], truth=turn(clip.truth),
                   camera_centre=turn(clip.camera_centre), theta=turn_poses(clip.model, clip.theta, back))
    return result, clip
