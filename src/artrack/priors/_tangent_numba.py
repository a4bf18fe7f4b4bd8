"""Compiled damped least-squares step of the tangent prior: (JᵀJ + λ²I)⁻¹ Jᵀ w per particle.

The NumPy path (:meth:`TangentPrior.displacement` with ``backend="numpy"``)
forms the normal equations with ``einsum`` and solves them with
``numpy.linalg.solve``; this kernel does the same in one ``prange`` loop over
particles — JᵀJ accumulated over the Jacobian's non-zero entries (a point
moves with its ancestors' DoFs only), then a Cholesky solve — so nothing
round-trips through memory. Tests compare the two.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..core._linalg_numba import cholesky_lower, cholesky_solve


@njit(parallel=True, cache=True, boundscheck=False)
def damped_step(J, w, lam2, out):
    N, R, D = J.shape
    for k in prange(N):
        A = np.zeros((D, D))
        b = np.zeros(D)
        y = np.empty(D)
        for r in range(R):
            wr = w[k, r]
            for i in range(D):
                v = J[k, r, i]
                if v != 0.0:
                    b[i] += v * wr
                    for j in range(i, D):
                        A[j, i] += v * J[k, r, j]  # lower triangle
        for i in range(D):
            A[i, i] += lam2
        # A is symmetric positive definite for λ > 0, so the factorisation cannot fail
        cholesky_lower(A)
        cholesky_solve(A, b, y, out[k])
