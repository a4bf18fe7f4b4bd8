"""Compiled inverse-CDF draws of the truncated Gaussian: the arithmetic of :func:`.angular.truncated_normal_reference`.

Element by element, the kernel does what the NumPy form does on whole arrays,
in the same order and with the same functions: Φ and Φ⁻¹ are scipy's own
compiled ``ndtr`` and ``ndtri`` (taken from :mod:`scipy.special.cython_special`
by address, the double-precision fused ``ndtr``), so every draw is bit-identical
to the NumPy form for the same uniforms. It saves work the NumPy form cannot
skip without a mask: Φ(-b) and Φ(-a) are evaluated only where the draw lies in
the upper half (``p > 1/2``), and Φ is not evaluated where float64 already
rounds it to exactly 0 or 1 (:data:`NDTR_ZERO_BELOW`, :data:`NDTR_ONE_ABOVE`,
checked against scipy by the tests), nor where its value cannot change the sum it enters: for
``a ≤ TAIL_BELOW`` scipy's Φ(a) lies in [0, TAIL_BOUND) (tested on a dense grid; the true Φ(-10) is
seven times below TAIL_BOUND, far beyond the function's few-ulp error), so with Φ(b) = 1 the
reference's ``1 - Φ(a)`` rounds to 1 and ``Φ(a) + u`` rounds to ``u`` whenever ``u ≥ U_MIN`` (its
half-ulp is then ≥ 2⁻⁷³ > TAIL_BOUND): ``p = u`` exactly, and likewise ``q = 1 - u`` in the upper
half when ``b ≥ -TAIL_BELOW`` and Φ(-a) = 1. The final clip to the box stays in NumPy,
whose tie rule for signed zeros depends on its loop, so the caller does it.

The functions are bound through ``llvmlite``'s symbol table under private
names, not as ctypes pointers, so the kernel can be cached on disk like the
project's other kernels (a ctypes pointer is a per-process address).
"""

from __future__ import annotations

import llvmlite.binding as llvm
from numba import njit, types
from numba.extending import get_cython_function_address

__all__ = ["NDTR_ONE_ABOVE", "NDTR_ZERO_BELOW", "TAIL_BELOW", "TAIL_BOUND", "U_MIN", "ndtr", "ndtri",
           "truncnorm_kernel"]

#: Φ(x) is exactly 1.0 in float64 for every x at or above this (with a margin over where scipy's Φ first rounds to 1).
NDTR_ONE_ABOVE = 9.0
#: Φ(x) is exactly 0.0 in float64 for every x at or below this (with a margin over where scipy's Φ underflows).
NDTR_ZERO_BELOW = -38.0
#: Φ(x) < TAIL_BOUND for every x at or below this: too small to change 1 - Φ(x) or u + Φ(x) for u ≥ U_MIN.
TAIL_BELOW = -10.0
TAIL_BOUND = 2.0 ** -74
U_MIN = 2.0 ** -20

# cython_special's cpdef functions take a trailing ``int __pyx_skip_dispatch`` (unused without a Python object)
_SIGNATURE = types.float64(types.float64, types.intc)
llvm.add_symbol("artrack_scipy_ndtr",
                get_cython_function_address("scipy.special.cython_special", "__pyx_fuse_1ndtr"))
llvm.add_symbol("artrack_scipy_ndtri", get_cython_function_address("scipy.special.cython_special", "ndtri"))
_ndtr = types.ExternalFunction("artrack_scipy_ndtr", _SIGNATURE)
_ndtri = types.ExternalFunction("artrack_scipy_ndtri", _SIGNATURE)


@njit(cache=True)
def ndtr(x: float) -> float:
    """Φ(x), the standard normal CDF: scipy's ``ndtr``, bit for bit."""
    return _ndtr(x, 0)


@njit(cache=True)
def ndtri(p: float) -> float:
    """Φ⁻¹(p), the standard normal quantile: scipy's ``ndtri``, bit for bit."""
    return _ndtri(p, 0)


@njit(cache=True, inline="always")
def _phi(x: float) -> float:
    """Φ(x), skipping the call where the float64 result is exactly 0 or 1 (NaN falls through to scipy)."""
    if x >= NDTR_ONE_ABOVE:
        return 1.0
    if x <= NDTR_ZERO_BELOW:
        return 0.0
    return _ndtr(x, 0)


@njit(cache=True, boundscheck=False, error_model="numpy")  # IEEE division: sd = 0 gives ±inf/NaN
def truncnorm_kernel(mu, sd, lower, upper, u, out) -> None:
    """``out = mu + sd · z`` with z the standardised draw of N(0, 1) on [a, b] at uniform ``u``; not clipped.

    All arguments (R, C) float64, broadcast by the caller (strides may be 0); ``a = (lower - mu) / sd``,
    ``b = (upper - mu) / sd``. The caller clips ``out`` to [lower, upper].
    """
    R, C = out.shape
    for i in range(R):
        for j in range(C):
            m = mu[i, j]
            s = sd[i, j]
            uu = u[i, j]
            a = (lower[i, j] - m) / s
            b = (upper[i, j] - m) / s
            pb = _phi(b)
            if pb == 1.0 and a <= TAIL_BELOW and uu >= U_MIN:
                p = uu  # = pa + uu * (pb - pa) exactly, as Φ(a) < TAIL_BOUND (module docstring)
            else:
                pa = _phi(a)
                p = pa + uu * (pb - pa)
            upper_half = p > 0.5
            if upper_half:
                # mirrored: Φ(b) = 1 - Φ(-b), so the inverse is taken in the upper tail at full precision
                qa = _phi(-a)
                v = 1.0 - uu
                if qa == 1.0 and b >= -TAIL_BELOW and v >= U_MIN:
                    q = v  # = qb + v * (qa - qb) exactly, as Φ(-b) < TAIL_BOUND
                else:
                    qb = _phi(-b)
                    q = qb + v * (qa - qb)
            else:
                q = p
            # np.clip(q, 1e-300, 1.0): NaN stays NaN
            if q < 1e-300:
                q = 1e-300
            elif q > 1.0:
                q = 1.0
            z = _ndtri(q, 0)
            if upper_half:
                z = -z
            out[i, j] = m + s * z
