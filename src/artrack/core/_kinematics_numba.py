"""Compiled forward kinematics + Jacobian (Numba, parallel over particles).

Same mathematics as :func:`artrack.core.kinematics._reference`; kept in its own
module so importing :mod:`artrack` does not pay Numba's compile time until a
kernel is first used. Every particle's work is independent, so the outer loop
is a ``prange``; inside, rotations are multiplied on scalars to keep the
3×3 products in registers.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, fastmath=False, boundscheck=False)
def _rotate_right(M, ax, ay, az, t):
    """M <- M @ R(axis, t) in place; M is (3, 3)."""
    c = np.cos(t)
    s = np.sin(t)
    C = 1.0 - c
    r00 = c + ax * ax * C
    r01 = ax * ay * C - az * s
    r02 = ax * az * C + ay * s
    r10 = ay * ax * C + az * s
    r11 = c + ay * ay * C
    r12 = ay * az * C - ax * s
    r20 = az * ax * C - ay * s
    r21 = az * ay * C + ax * s
    r22 = c + az * az * C
    for i in range(3):
        m0 = M[i, 0]
        m1 = M[i, 1]
        m2 = M[i, 2]
        M[i, 0] = m0 * r00 + m1 * r10 + m2 * r20
        M[i, 1] = m0 * r01 + m1 * r11 + m2 * r21
        M[i, 2] = m0 * r02 + m1 * r12 + m2 * r22


@njit(cache=True, fastmath=False, boundscheck=False, inline="always")
def fk_one(th, parents, offsets, starts, stops, kind, axis, pos, R, waxis):
    """One pose: positions ``pos`` (J, 3), frames ``R`` (J, 3, 3) and world DoF axes ``waxis`` (D, 3).

    The per-pose core shared by every compiled kernel (batched kinematics,
    projection, the scipy baseline), so the tree walk exists once.
    Translations act in the parent's frame; a rotation's world axis is taken
    before it turns the frame (the same either way, as R(a) a = a).
    """
    J = parents.shape[0]
    for j in range(J):
        par = parents[j]
        tx = offsets[j, 0]
        ty = offsets[j, 1]
        tz = offsets[j, 2]
        for n in range(starts[j], stops[j]):
            if kind[n] == 1:
                v = th[n]
                tx += v * axis[n, 0]
                ty += v * axis[n, 1]
                tz += v * axis[n, 2]
        if par < 0:
            for a in range(3):
                for b in range(3):
                    R[j, a, b] = 1.0 if a == b else 0.0
            pos[j, 0] = tx
            pos[j, 1] = ty
            pos[j, 2] = tz
        else:
            for a in range(3):
                pos[j, a] = pos[par, a] + R[par, a, 0] * tx + R[par, a, 1] * ty + R[par, a, 2] * tz
                for b in range(3):
                    R[j, a, b] = R[par, a, b]
        for n in range(starts[j], stops[j]):
            ax = axis[n, 0]
            ay = axis[n, 1]
            az = axis[n, 2]
            if kind[n] == 1:
                if par < 0:
                    waxis[n, 0] = ax
                    waxis[n, 1] = ay
                    waxis[n, 2] = az
                else:
                    for a in range(3):
                        waxis[n, a] = R[par, a, 0] * ax + R[par, a, 1] * ay + R[par, a, 2] * az
            else:
                for a in range(3):
                    waxis[n, a] = R[j, a, 0] * ax + R[j, a, 1] * ay + R[j, a, 2] * az
                _rotate_right(R[j], ax, ay, az, th[n])


@njit(cache=True, fastmath=False, boundscheck=False, inline="always")
def jacobian_column(n, i, kind, dof_joint, waxis, pos):
    """∂pos_i/∂θ_n as (c0, c1, c2): the world axis for a translation, r_n × Δ_ni for a rotation."""
    wx = waxis[n, 0]
    wy = waxis[n, 1]
    wz = waxis[n, 2]
    if kind[n] == 1:
        return wx, wy, wz
    j = dof_joint[n]
    dx = pos[i, 0] - pos[j, 0]
    dy = pos[i, 1] - pos[j, 1]
    dz = pos[i, 2] - pos[j, 2]
    return wy * dz - wz * dy, wz * dx - wx * dz, wx * dy - wy * dx


@njit(parallel=True, cache=True, fastmath=False, boundscheck=False)
def fk_kernel(theta, parents, offsets, starts, stops, kind, axis, dof_joint, ptr, idx,
              pos, rot_out, jac, want_rot, want_jac):
    N = theta.shape[0]
    D = theta.shape[1]
    J = parents.shape[0]
    for k in prange(N):
        R = np.empty((J, 3, 3))
        waxis = np.empty((D, 3))
        pk = pos[k]
        fk_one(theta[k], parents, offsets, starts, stops, kind, axis, pk, R, waxis)
        if want_rot:
            for j in range(J):
                for a in range(3):
                    for b in range(3):
                        rot_out[k, j, a, b] = R[j, a, b]
        if want_jac:
            Jk = jac[k]
            for r in range(3 * J):
                for n in range(D):
                    Jk[r, n] = 0.0
            for n in range(D):
                for q in range(ptr[n], ptr[n + 1]):
                    i = idx[q]
                    c0, c1, c2 = jacobian_column(n, i, kind, dof_joint, waxis, pk)
                    Jk[3 * i, n] = c0
                    Jk[3 * i + 1, n] = c1
                    Jk[3 * i + 2, n] = c2
