"""Compiled forward kinematics + Jacobian (Numba, parallel over particles).

Same mathematics as :func:`artrack.kinematics._reference`; kept in its own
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


@njit(parallel=True, cache=True, fastmath=False, boundscheck=False)
def fk_kernel(theta, parents, offsets, starts, stops, kind, axis, dof_joint, ptr, idx,
              pos, rot_out, jac, want_rot, want_jac):
    N = theta.shape[0]
    D = theta.shape[1]
    J = parents.shape[0]
    for k in prange(N):
        R = np.empty((J, 3, 3))
        waxis = np.empty((D, 3))
        for j in range(J):
            par = parents[j]
            tx = offsets[j, 0]
            ty = offsets[j, 1]
            tz = offsets[j, 2]
            for n in range(starts[j], stops[j]):
                if kind[n] == 1:
                    v = theta[k, n]
                    tx += v * axis[n, 0]
                    ty += v * axis[n, 1]
                    tz += v * axis[n, 2]
            if par < 0:
                for a in range(3):
                    for b in range(3):
                        R[j, a, b] = 1.0 if a == b else 0.0
                pos[k, j, 0] = tx
                pos[k, j, 1] = ty
                pos[k, j, 2] = tz
            else:
                for a in range(3):
                    pos[k, j, a] = (pos[k, par, a] + R[par, a, 0] * tx + R[par, a, 1] * ty
                                    + R[par, a, 2] * tz)
                    for b in range(3):
                        R[j, a, b] = R[par, a, b]
            for n in range(starts[j], stops[j]):
                ax = axis[n, 0]
                ay = axis[n, 1]
                az = axis[n, 2]
                if kind[n] == 1:
                    if want_jac:
                        # translations act in the parent's frame
                        if par < 0:
                            waxis[n, 0] = ax
                            waxis[n, 1] = ay
                            waxis[n, 2] = az
                        else:
                            for a in range(3):
                                waxis[n, a] = R[par, a, 0] * ax + R[par, a, 1] * ay + R[par, a, 2] * az
                else:
                    if want_jac:
                        for a in range(3):
                            waxis[n, a] = R[j, a, 0] * ax + R[j, a, 1] * ay + R[j, a, 2] * az
                    _rotate_right(R[j], ax, ay, az, theta[k, n])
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
                wx = waxis[n, 0]
                wy = waxis[n, 1]
                wz = waxis[n, 2]
                j = dof_joint[n]
                if kind[n] == 1:
                    for q in range(ptr[n], ptr[n + 1]):
                        i = idx[q]
                        Jk[3 * i, n] = wx
                        Jk[3 * i + 1, n] = wy
                        Jk[3 * i + 2, n] = wz
                else:
                    px = pos[k, j, 0]
                    py = pos[k, j, 1]
                    pz = pos[k, j, 2]
                    for q in range(ptr[n], ptr[n + 1]):
                        i = idx[q]
                        dx = pos[k, i, 0] - px
                        dy = pos[k, i, 1] - py
                        dz = pos[k, i, 2] - pz
                        Jk[3 * i, n] = wy * dz - wz * dy
                        Jk[3 * i + 1, n] = wz * dx - wx * dz
                        Jk[3 * i + 2, n] = wx * dy - wy * dx
