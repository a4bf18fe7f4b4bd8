"""The angular prior (paper Eq. 2): a Gaussian on the joint angles, restricted to the box.

p(θ_t | θ_{t-1}) ∝ N(θ_t | θ_{t-1}, Σ_θ) · U_Θ(θ_t) with Σ_θ diagonal, so the
restriction factorises: every component is an exact one-dimensional truncated
Gaussian on [l_n, u_n] (drawn with :data:`scipy.stats.truncnorm`, which stays
accurate far in the tails), never a clamped one. Its spatial spread is
J Σ_θ Jᵀ (Sec. 2): it grows along every chain, since every joint above an
end-effector adds its variance times the squared lever arm.
"""

from __future__ import annotations

import numpy as np
from scipy import special

from ..io.bvh import Motion
from ..core.skeleton import Skeleton
from ._truncnorm_numba import truncnorm_kernel
from .base import FirstOrderPrior, check_rng, check_skeleton, check_theta_prev, check_variances
from .learning import ANGLE_FLOOR, difference_variances, dof_scales
from ..errors import ArgumentError

__all__ = ["AngularPrior"]


def truncated_normal(mu, sd, lower, upper, rng: np.random.Generator) -> np.ndarray:
    """Exact draws of N(mu, sd²) restricted to [lower, upper], by inverting the CDF (see the reference below).

    Bit-identical to :func:`truncated_normal_reference` for the same ``rng`` state: the same uniforms
    ``rng.random(mu.shape)``, then the compiled kernel of :mod:`._truncnorm_numba`, which does the same
    float64 arithmetic per element and skips the Φ evaluations the result does not use. Arguments broadcast
    as in NumPy (mu (N, D), sd (D,) or (N, D), lower/upper (D,) with ±inf allowed). Inputs that are not all
    C-contiguous float64, and all-scalar calls, take the reference: NumPy's final clip resolves ties between
    ±0 by its loop, which follows the operands' layout, so the kernel path keeps the layout the reference has.
    """
    arrays = [np.asarray(v) for v in (mu, sd, lower, upper)]
    shape = np.broadcast_shapes(*(v.shape for v in arrays))
    if shape == () or any(v.dtype != np.float64 or not v.flags.c_contiguous for v in arrays):
        return truncated_normal_reference(mu, sd, lower, upper, rng)
    u = rng.random(np.shape(mu))
    x = np.empty(shape)
    if x.size:
        rows = (1, shape[0]) if len(shape) == 1 else (-1, shape[-1])
        flat = [np.broadcast_to(v, shape).reshape(rows) for v in (*arrays, u)]
        truncnorm_kernel(*flat, x.reshape(rows))
    # NumPy's own clip on the same operands and layout as the reference (its ±0 tie rule depends on its loop)
    return np.clip(x, lower, upper, out=x)


def truncated_normal_reference(mu, sd, lower, upper, rng: np.random.Generator) -> np.ndarray:
    """Exact draws of N(mu, sd²) restricted to [lower, upper], by inverting the CDF: the plain NumPy form.

    ``u ~ U(Φ(a), Φ(b))`` and ``x = mu + sd Φ⁻¹(u)`` with ``a, b`` the
    standardised bounds. The mean always lies inside the box here (θ_{t-1} is
    a pose within the limits), so ``Φ(a) ≤ 1/2 ≤ Φ(b)`` and no tail cancels:
    each side is computed where Φ is accurate, mirroring the upper half
    (``Φ(b) = 1 - Φ(-b)``) so that draws near either limit keep full
    precision. This is as exact as scipy's ``truncnorm`` and far cheaper per
    call; the tests compare the two by a Kolmogorov-Smirnov test.
    """
    a = (lower - mu) / sd
    b = (upper - mu) / sd
    pa, pb = special.ndtr(a), special.ndtr(b)
    u = rng.random(np.shape(mu))
    p = pa + u * (pb - pa)
    # draw in whichever tail is nearer so the inverse CDF stays accurate
    upper_half = p > 0.5
    qb = special.ndtr(-b)
    q = np.where(upper_half, qb + (1.0 - u) * (special.ndtr(-a) - qb), p)
    z = special.ndtri(np.clip(q, 1e-300, 1.0))
    z = np.where(upper_half, -z, z)
    # the draw is inside [l, u] mathematically; clipping only removes rounding at the ends
    return np.clip(mu + sd * z, lower, upper)


class AngularPrior(FirstOrderPrior):
    """N(θ_{t-1}, diag(variances)) truncated to the joint limits.

    Parameters
    ----------
    skeleton : the tracking skeleton
    variances : (D,) variances of the one-frame change of each DoF (rad², m² for translations)
    """

    name = "angular"

    def __init__(self, skeleton: Skeleton, variances):
        self.skeleton = check_skeleton(skeleton)
        self.variances = check_variances(variances, skeleton.n_dof)
        self.std = np.sqrt(self.variances)
        self.last_info = None

    def __repr__(self):
        return f"AngularPrior({self.skeleton.name!r}, D={self.skeleton.n_dof})"

    # ------------------------------------------------------------------ learning
    @classmethod
    def from_angles(cls, skeleton: Skeleton, theta, scales: dict | None = None,
                    floor: float = ANGLE_FLOOR) -> AngularPrior:
        """Variances of the frame-to-frame changes of ``theta`` (T, D) angles of ``skeleton``.

        ``scales``: ``{DoF or point name: factor}`` multiplying those DoFs' standard deviations.
        """
        th = np.asarray(theta, dtype=np.float64)
        if th.ndim != 2 or th.shape[1] != skeleton.n_dof:
            raise ArgumentError(f"theta must have shape (T, {skeleton.n_dof}), got {th.shape}")
        var = difference_variances(th, floor, "theta")
        return cls(skeleton, np.maximum(var * dof_scales(skeleton, scales) ** 2, floor))

    @classmethod
    def from_motion(cls, motion: Motion, model: Skeleton | None = None, scales: dict | None = None,
                    floor: float = ANGLE_FLOOR, fit=None) -> AngularPrior:
        """Learn from a recording: fit the tracking skeleton's angles (:func:`artrack.fit_angles`),
        then take the variances of their frame-to-frame changes. ``fit``: a precomputed FitResult."""
        from ..manifold.fitting import fit_angles

        if fit is None:
            fit = fit_angles(motion, model)
        return cls.from_angles(fit.model, fit.theta, scales=scales, floor=floor)

    def with_scales(self, scales: dict) -> AngularPrior:
        """A copy with the std of some DoFs (or all DoFs of some points) multiplied by factors."""
        return type(self)(self.skeleton, np.maximum(self.variances * dof_scales(self.skeleton, scales) ** 2,
                                                    ANGLE_FLOOR))

    # ------------------------------------------------------------------ sampling
    def sample(self, theta_prev, rng: np.random.Generator, return_info: bool = False):
        """One draw per particle: ``theta_prev`` (N, D) -> (N, D), inside the limits."""
        rng = check_rng(rng)
        mu, single = check_theta_prev(self.skeleton, theta_prev)
        theta = truncated_normal(mu, self.std, self.skeleton.lower, self.skeleton.upper, rng)
        self.last_info = None
        out = theta[0] if single else theta
        return (out, None) if return_info else out

    def spatial_covariance(self, theta) -> np.ndarray:
        """Linearised covariance of the end-effectors, J Σ_θ Jᵀ (N, 3L, 3L), m² (paper Sec. 2)."""
        from ..core.kinematics import spatial_covariance

        return spatial_covariance(self.skeleton, theta, self.variances)
