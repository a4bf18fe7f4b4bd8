"""Forward kinematics, its analytic Jacobian, and the spatial covariance J Σ Jᵀ.

Forward kinematics (paper Eq. 1) walks the tree from the root outward: every
point is its parent's position plus the parent's rotation applied to its offset,
and its frame is the parent's frame turned by the point's own rotations.

The Jacobian column of angle ``n`` at point ``l`` is ``r_n × Δ_nl`` (Sec. 1.1):
``r_n`` the rotation axis in world coordinates and ``Δ_nl`` the vector from the
joint to the point; a translation DoF contributes its world axis to every point
it moves; entries are zero for points that are not below the DoF's joint.

Two implementations compute the same thing: a plain NumPy reference that loops
over points with the particles batched (``backend="numpy"``) and a compiled
Numba kernel, parallel over particles (``backend="numba"``, the default). Tests
compare them.

Shapes: ``theta`` (N, D) or (D,); positions (N, J, 3) metres; world rotations
(N, J, 3, 3); Jacobian (N, 3J, D) with rows ordered (point, xyz). A 1-D
``theta`` gives results without the leading N axis.
"""

from __future__ import annotations

import numpy as np

from .skeleton import ROTATION, TRANSLATION, Skeleton
from ..errors import ArgumentError

__all__ = [
    "forward_kinematics",
    "jacobian",
    "forward_kinematics_and_jacobian",
    "end_effector_positions",
    "end_effector_jacobian",
    "spatial_covariance",
    "end_effector_spread",
    "axis_angle_matrix",
]


def axis_angle_matrix(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about a unit ``axis`` (3,) by ``angle`` (N,) radians -> (N, 3, 3)."""
    a = np.asarray(axis, dtype=float)
    t = np.asarray(angle, dtype=float)
    c, s = np.cos(t), np.sin(t)
    C = 1.0 - c
    x, y, z = a
    R = np.empty(t.shape + (3, 3))
    R[..., 0, 0] = c + x * x * C
    R[..., 0, 1] = x * y * C - z * s
    R[..., 0, 2] = x * z * C + y * s
    R[..., 1, 0] = y * x * C + z * s
    R[..., 1, 1] = c + y * y * C
    R[..., 1, 2] = y * z * C - x * s
    R[..., 2, 0] = z * x * C - y * s
    R[..., 2, 1] = z * y * C + x * s
    R[..., 2, 2] = c + z * z * C
    return R


# --------------------------------------------------------------------------- reference
def _reference(skeleton: Skeleton, theta: np.ndarray, want_jacobian: bool):
    """NumPy reference: loop over points, particles batched. theta (N, D)."""
    N, D = theta.shape
    J = skeleton.n_joints
    pos = np.empty((N, J, 3))
    rot = np.empty((N, J, 3, 3))
    world_axis = np.zeros((N, D, 3))
    eye = np.broadcast_to(np.eye(3), (N, 3, 3))
    for j in range(J):
        par = skeleton.parents[j]
        sl = skeleton.dof_slices[j]
        dofs = range(sl.start, sl.stop)
        local = np.broadcast_to(skeleton.offsets[j], (N, 3)).copy()
        for n in dofs:
            if skeleton.dof_kind[n] == TRANSLATION:
                local += theta[:, n, None] * skeleton.dof_axis[n]
        R_parent = eye if par < 0 else rot[:, par]
        p_parent = np.zeros((N, 3)) if par < 0 else pos[:, par]
        pos[:, j] = p_parent + np.einsum("nij,nj->ni", R_parent, local)
        R = np.array(R_parent)
        for n in dofs:
            if skeleton.dof_kind[n] == TRANSLATION:
                world_axis[:, n] = R_parent @ skeleton.dof_axis[n]
            else:
                world_axis[:, n] = R @ skeleton.dof_axis[n]
                R = R @ axis_angle_matrix(skeleton.dof_axis[n], theta[:, n])
        rot[:, j] = R
    if not want_jacobian:
        return pos, rot, None
    jac = np.zeros((N, J, 3, D))
    moves = skeleton.dof_moves
    for n in range(D):
        targets = np.flatnonzero(moves[n])
        if targets.size == 0:
            continue
        axis = world_axis[:, n]
        column = jac[..., n]  # (N, J, 3) view
        if skeleton.dof_kind[n] == ROTATION:
            delta = pos[:, targets] - pos[:, skeleton.dof_joint[n], None]
            column[:, targets] = np.cross(axis[:, None, :], delta)
        else:
            column[:, targets] = axis[:, None, :]
    return pos, rot, jac.reshape(N, 3 * J, D)


# --------------------------------------------------------------------------- compiled
def _structure(skeleton: Skeleton):
    """Flat arrays the compiled kernel needs, cached on the skeleton."""
    cache = skeleton._cache
    if "kernel_structure" not in cache:
        J = skeleton.n_joints
        starts = np.array([s.start for s in skeleton.dof_slices], dtype=np.int64)
        stops = np.array([s.stop for s in skeleton.dof_slices], dtype=np.int64)
        moves = skeleton.dof_moves
        ptr = np.zeros(skeleton.n_dof + 1, dtype=np.int64)
        ptr[1:] = np.cumsum(moves.sum(axis=1))
        idx = np.concatenate([np.flatnonzero(m) for m in moves]).astype(np.int64) if skeleton.n_dof else np.zeros(0, np.int64)
        cache["kernel_structure"] = (
            np.ascontiguousarray(skeleton.parents), np.ascontiguousarray(skeleton.offsets),
            starts, stops, np.ascontiguousarray(skeleton.dof_kind),
            np.ascontiguousarray(skeleton.dof_axis), np.ascontiguousarray(skeleton.dof_joint),
            ptr, idx, J)
    return cache["kernel_structure"]


def _compiled(skeleton: Skeleton, theta: np.ndarray, want_rotations: bool, want_jacobian: bool,
              out_positions=None, out_jacobian=None):
    from ._kinematics_numba import fk_kernel

    parents, offsets, starts, stops, kind, axis, dof_joint, ptr, idx, J = _structure(skeleton)
    N, D = theta.shape
    pos = _out(out_positions, (N, J, 3), "out_positions")
    rot = np.empty((N, J, 3, 3)) if want_rotations else np.empty((0, J, 3, 3))
    jac = _out(out_jacobian, (N, 3 * J, D), "out_jacobian") if want_jacobian else np.empty((0, 3 * J, D))
    fk_kernel(np.ascontiguousarray(theta), parents, offsets, starts, stops, kind, axis, dof_joint,
              ptr, idx, pos, rot, jac, want_rotations, want_jacobian)
    return pos, (rot if want_rotations else None), (jac if want_jacobian else None)


def _out(buf, shape, name):
    if buf is None:
        return np.empty(shape)
    if buf.shape != shape or buf.dtype != np.float64 or not buf.flags.c_contiguous:
        raise ArgumentError(f"{name} must be a C-contiguous float64 array of shape {shape}, got "
                         f"{buf.dtype} {buf.shape}")
    return buf


def _run(skeleton, theta, want_rotations, want_jacobian, backend, out_positions=None, out_jacobian=None):
    if not isinstance(skeleton, Skeleton):
        raise TypeError(f"expected a Skeleton, got {type(skeleton).__name__}")
    arr, single = skeleton.check_theta(theta)
    if backend == "numpy":
        pos, rot, jac = _reference(skeleton, arr, want_jacobian)
    elif backend == "numba":
        pos, rot, jac = _compiled(skeleton, arr, want_rotations, want_jacobian, out_positions, out_jacobian)
    else:
        raise ArgumentError(f"backend must be 'numba' or 'numpy', got {backend!r}")
    if single:
        pos = pos[0]
        rot = None if rot is None else rot[0]
        jac = None if jac is None else jac[0]
    return pos, rot, jac


def forward_kinematics(skeleton: Skeleton, theta, *, rotations: bool = False, backend: str = "numba",
                       out=None):
    """Positions of every point of ``skeleton.joint_names``.

    Parameters
    ----------
    theta : (N, D) or (D,) array, radians / metres
    rotations : bool
        Also return the world rotation of every point's frame.
    backend : "numba" (compiled, default) or "numpy" (reference)
    out : optional (N, J, 3) float64 buffer to write positions into (numba only)

    Returns
    -------
    positions : (N, J, 3) metres, and rotations (N, J, 3, 3) when requested.
    """
    pos, rot, _ = _run(skeleton, theta, rotations, False, backend, out_positions=out)
    return (pos, rot) if rotations else pos


def jacobian(skeleton: Skeleton, theta, *, backend: str = "numba", out=None) -> np.ndarray:
    """Analytic Jacobian ∂positions/∂θ, shape (N, 3J, D), rows ordered (point, xyz)."""
    return _run(skeleton, theta, False, True, backend, out_jacobian=out)[2]


def forward_kinematics_and_jacobian(skeleton: Skeleton, theta, *, backend: str = "numba",
                                    out_positions=None, out_jacobian=None):
    """Both in one pass: positions (N, J, 3) and Jacobian (N, 3J, D)."""
    pos, _, jac = _run(skeleton, theta, False, True, backend, out_positions, out_jacobian)
    return pos, jac


def _ee_rows(skeleton: Skeleton) -> np.ndarray:
    ee = skeleton.end_effectors
    return (3 * ee[:, None] + np.arange(3)).reshape(-1)


def end_effector_positions(skeleton: Skeleton, theta, *, backend: str = "numba") -> np.ndarray:
    """F(θ): positions of the L end-effectors, (N, L, 3) (or (L, 3))."""
    pos = forward_kinematics(skeleton, theta, backend=backend)
    return pos[..., skeleton.end_effectors, :]


def end_effector_jacobian(skeleton: Skeleton, theta, *, backend: str = "numba"):
    """F(θ) (N, L, 3) and J_θ = ∂F/∂θ (N, 3L, D) for the end-effectors."""
    pos, jac = forward_kinematics_and_jacobian(skeleton, theta, backend=backend)
    return pos[..., skeleton.end_effectors, :], jac[..., _ee_rows(skeleton), :]


def _as_covariance(sigma_theta, D: int) -> np.ndarray:
    s = np.asarray(sigma_theta, dtype=float)
    if s.ndim == 0:
        s = np.full(D, float(s))
    if s.shape == (D,):
        if np.any(s < 0):
            raise ArgumentError("variances in sigma_theta must be non-negative")
        return np.diag(s)
    if s.shape == (D, D):
        return s
    raise ArgumentError(f"sigma_theta must be a scalar variance, ({D},) variances or a ({D}, {D}) covariance, "
                     f"got shape {s.shape}")


def spatial_covariance(skeleton: Skeleton, theta, sigma_theta, *, backend: str = "numba") -> np.ndarray:
    """Linearised covariance of F(θ) under an angular prior (paper Sec. 2): J Σ_θ Jᵀ.

    Parameters
    ----------
    theta : (N, D) or (D,) mean pose(s)
    sigma_theta : scalar, (D,) variances or (D, D) covariance of the angles (rad², m²)

    Returns
    -------
    (N, 3L, 3L) or (3L, 3L) covariance of the end-effector coordinates, m².
    """
    _, jac = end_effector_jacobian(skeleton, theta, backend=backend)
    cov = _as_covariance(sigma_theta, skeleton.n_dof)
    return jac @ cov @ np.swapaxes(jac, -1, -2)


def end_effector_spread(covariance: np.ndarray) -> np.ndarray:
    """Spatial standard deviation per end-effector: sqrt(trace of its 3×3 block), metres.

    This is the root-mean-square distance of a sample from the mean position.
    ``covariance`` (..., 3L, 3L) -> (..., L).
    """
    c = np.asarray(covariance)
    L = c.shape[-1] // 3
    diag = np.diagonal(c, axis1=-2, axis2=-1).reshape(c.shape[:-2] + (L, 3))
    return np.sqrt(np.clip(diag.sum(axis=-1), 0.0, None))
