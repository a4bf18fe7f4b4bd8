"""Benchmark section ``kinematics``: forward kinematics + Jacobian of 1500 poses.

The tracking skeleton of ``wave-both-hands_normal_001.bvh`` (28 DoF, 16
points) at 1500 random poses inside its joint limits. artrack computes every
point's position and the full (N, 3J, D) Jacobian in one batched call (output
buffers reused, as the particle filter does). The comparison is pinocchio on
the equivalent model — one revolute or prismatic joint per degree of freedom,
an operational frame per point — called one pose at a time in a Python loop,
as a user would: ``computeJointJacobians`` (which includes the forward pass),
``updateFramePlacements`` and ``getFrameJacobian`` for every point, in the
world-aligned frame (``pinocchio_ms``, the same work as ours). Both results are
checked against each other. ``pinocchio_core_ms`` times the first two calls
alone, without reading any Jacobian out, as a lower bound on pinocchio's cost.
"""

from __future__ import annotations

import numpy as np

from . import best_of
from .data import bench_model

N_PARTICLES = 1500


def random_poses(skeleton, n, rng):
    """Uniform poses in the box, unbounded DoFs drawn in [-1, 1] (rad or m) around 0."""
    lo = np.where(np.isfinite(skeleton.lower), skeleton.lower, -1.0)
    hi = np.where(np.isfinite(skeleton.upper), skeleton.upper, 1.0)
    return rng.uniform(lo, hi, size=(n, skeleton.n_dof))


def pinocchio_dof_order(skeleton, point: int | None = None) -> list[int]:
    """Our DoF indices in pinocchio's joint order (of one point, or of all): per point, in θ order,
    translations first (BVH semantics: they act in the parent's frame, before the rotations)."""
    from ..core.skeleton import TRANSLATION

    if point is None:
        return [n for j in range(skeleton.n_joints) for n in pinocchio_dof_order(skeleton, j)]
    sl = skeleton.dof_slices[point]
    dofs = list(range(sl.start, sl.stop))
    return [n for n in dofs if skeleton.dof_kind[n] == TRANSLATION] + \
           [n for n in dofs if skeleton.dof_kind[n] != TRANSLATION]


def pinocchio_model(skeleton):
    """An equivalent pinocchio model: a joint per DoF, an OP_FRAME per point."""
    import pinocchio as pin

    from ..core.skeleton import TRANSLATION

    model = pin.Model()
    last_joint = {}  # point -> pinocchio joint id carrying its frame
    frames = []
    for j in range(skeleton.n_joints):
        parent = skeleton.parents[j]
        parent_joint = 0 if parent < 0 else last_joint[parent]
        offset = skeleton.offsets[j]
        dofs = pinocchio_dof_order(skeleton, j)
        current = parent_joint
        placement = pin.SE3(np.eye(3), np.array(offset, dtype=float))
        for n in dofs:
            ax = "XYZ"[int(np.argmax(skeleton.dof_axis[n]))]
            jm = getattr(pin, f"JointModel{'P' if skeleton.dof_kind[n] == TRANSLATION else 'R'}{ax}")()
            current = model.addJoint(current, jm, placement, skeleton.dof_names[n])
            placement = pin.SE3.Identity()
        last_joint[j] = current
        frames.append(model.addFrame(pin.Frame(skeleton.joint_names[j], current, placement,
                                               pin.FrameType.OP_FRAME)))
    return model, frames


def _pinocchio_loop(pin, model, data, frames, qs):
    out_p = np.empty((len(qs), len(frames), 3))
    out_j = np.empty((len(qs), 3 * len(frames), model.nv))
    ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for k, q in enumerate(qs):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for i, f in enumerate(frames):
            out_p[k, i] = data.oMf[f].translation
            out_j[k, 3 * i:3 * i + 3] = pin.getFrameJacobian(model, data, f, ref)[:3]
    return out_p, out_j


def run() -> dict:
    from ..core.kinematics import forward_kinematics_and_jacobian

    _, skeleton, clip = bench_model()
    rng = np.random.default_rng(0)
    theta = random_poses(skeleton, N_PARTICLES, rng)
    pos = np.empty((N_PARTICLES, skeleton.n_joints, 3))
    jac = np.empty((N_PARTICLES, 3 * skeleton.n_joints, skeleton.n_dof))
    ms = best_of(lambda: forward_kinematics_and_jacobian(skeleton, theta, out_positions=pos, out_jacobian=jac),
                 repeat=30)
    result = {
        "clip": clip, "ms": round(ms, 4), "particles": N_PARTICLES, "dof": skeleton.n_dof,
        "points": skeleton.n_joints, "end_effectors": skeleton.n_end_effectors,
        "reference_numpy_ms": round(best_of(
            lambda: forward_kinematics_and_jacobian(skeleton, theta, backend="numpy"), repeat=3), 3),
    }
    try:
        import pinocchio as pin
    except ImportError:
        result["pinocchio_ms"] = None
        result["speedup_vs_pinocchio"] = None
        result["pinocchio_note"] = "pinocchio not installed: pip install 'artrack[bench]'"
        return result
    model, frames = pinocchio_model(skeleton)
    data = model.createData()
    order = pinocchio_dof_order(skeleton)  # pinocchio's q follows its joint creation order
    qs = [np.ascontiguousarray(t[order]) for t in theta]
    p_pin, j_pin = _pinocchio_loop(pin, model, data, frames, qs)
    forward_kinematics_and_jacobian(skeleton, theta, out_positions=pos, out_jacobian=jac)
    j_ours = jac[:, :, order]
    result["max_abs_difference_positions_m"] = float(np.abs(p_pin - pos).max())
    result["max_abs_difference_jacobian"] = float(np.abs(j_pin - j_ours).max())
    pin_ms = best_of(lambda: _pinocchio_loop(pin, model, data, frames, qs), repeat=3)
    result["pinocchio_ms"] = round(pin_ms, 3)
    # the bare minimum pinocchio needs for the same numbers, without extracting them
    def core():
        for q in qs:
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
    result["pinocchio_core_ms"] = round(best_of(core, repeat=3), 3)
    result["speedup_vs_pinocchio"] = round(pin_ms / ms, 2)
    result["pinocchio_version"] = pin.__version__
    return result
