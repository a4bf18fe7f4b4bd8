"""Small dense linear algebra for the compiled kernels: Cholesky factor and solve in place.

Shared by the projection's damped Gauss–Newton step and the tangent prior's
damped least squares, which both solve a D × D symmetric positive-definite
system per particle inside a ``prange`` loop (D = 28), where calling LAPACK
per particle would cost more than the arithmetic.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, boundscheck=False, inline="always")
def cholesky_lower(A) -> bool:
    """A = L Lᵀ in place: reads the lower triangle of A (D, D), writes L there.

    Returns False (A left partly overwritten) when A is not positive definite.
    """
    D = A.shape[0]
    for j in range(D):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if not s > 0.0:
            return False
        d = np.sqrt(s)
        A[j, j] = d
        for i in range(j + 1, D):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    return True


@njit(cache=True, boundscheck=False, inline="always")
def cholesky_solve(L, b, y, out) -> None:
    """Solve L Lᵀ x = b into ``out`` with the factor from :func:`cholesky_lower`; ``y`` is scratch.

    ``b`` is only read before ``out`` is written, so the two may be the same array.
    """
    D = L.shape[0]
    for i in range(D):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(D - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, D):
            s -= L[k, i] * out[k]
        out[i] = s / L[i, i]
