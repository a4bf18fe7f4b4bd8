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


@njit(parallel=True, cache=True, boundscheck=False)
def damped_step(J, w, lam2, out):
    N, R, D = J.shape
    for k in prange(N):
        A = np.zeros((D, D))
        b = np.zeros(D)
        for r in range(R):
            wr = w[k, r]
            for i in range(D):
                v = J[k, r, i]
                if v != 0.0:
                    b[i] += v * wr
                    for j in range(i, D):
                        A[i, j] += v * J[k, r, j]
        for i in range(D):
            A[i, i] += lam2
        # Cholesky A = L Lᵀ in the lower triangle (A is symmetric positive definite for λ > 0)
        for j in range(D):
            s = A[j, j]
            for p in range(j):
                s -= A[j, p] * A[j, p]
            A[j, j] = np.sqrt(s)
            for i in range(j + 1, D):
                s = A[j, i]  # upper triangle holds the original entries
                for p in range(j):
                    s -= A[i, p] * A[j, p]
                A[i, j] = s / A[j, j]
        # forward then backward substitution
        y = np.empty(D)
        for i in range(D):
            s = b[i]
            for p in range(i):
                s -= A[i, p] * y[p]
            y[i] = s / A[i, i]
        for i in range(D - 1, -1, -1):
            s = y[i]
            for p in range(i + 1, D):
                s -= A[p, i] * out[k, p]
            out[k, i] = s / A[i, i]
