"""The tangent-space prior (paper Eqs. 7–8): a spatial Gaussian in the tangent space at F(θ_{t-1}).

w ~ N(0, Σ) in R^{3L}; θ_t = clip(θ_{t-1} + J⁺ w, l, u), with J = ∂F/∂θ at
θ_{t-1}. Its density before the truncation is N(θ | θ_{t-1}, J⁺ Σ J⁺ᵀ).

Rank loss. J loses rank whenever a DoF moves no end-effector to first order:
the twist of a straight arm or leg, the neck's twist with the head straight
above it. The plain (JᵀJ)⁻¹Jᵀ then does not exist, and near such poses it
turns centimetres into radians. We use the damped pseudo-inverse
J⁺ = (JᵀJ + λ² I)⁻¹ Jᵀ = V diag(s / (s² + λ²)) Uᵀ with λ = ``damping``
(default 0.02 m/rad): a singular value s ≫ λ is inverted almost exactly
(s = 0.2 m/rad, a 20 cm lever, to 1 %), a vanishing one gives no motion,
and no direction gains more than 1/(2λ) = 25 rad per metre. ``damping=0``
gives the Moore–Penrose pseudo-inverse (singular values below 1e-10·s_max
dropped).
"""

from __future__ import annotations

import numpy as np

from ..core.kinematics import end_effector_jacobian
from ..core.skeleton import Skeleton
from ._spatial import SpatialLearning
from .base import FirstOrderPrior, check_rng, check_skeleton, check_theta_prev, check_variances
from ..errors import ArgumentError

__all__ = ["TangentPrior"]

_RCOND = 1e-10


class TangentPrior(FirstOrderPrior, SpatialLearning):
    """Gaussian in the tangent space of the pose manifold, mapped to angles by J⁺ and truncated.

    Parameters
    ----------
    skeleton : the tracking skeleton
    variances : (3L,) variances of the one-frame change of every end-effector coordinate, m²
    damping : λ of the damped pseudo-inverse, metres per radian (>= 0; see the module docstring)
    """

    name = "tangent"

    def __init__(self, skeleton: Skeleton, variances, damping: float = 0.02):
        if not (np.isfinite(damping) and damping >= 0):
            raise ArgumentError(f"damping must be a finite number >= 0, got {damping!r}")
        self.skeleton = check_skeleton(skeleton)
        self.variances = check_variances(variances, 3 * skeleton.n_end_effectors)
        self.std = np.sqrt(self.variances)
        self.damping = float(damping)
        self.last_info = None

    def __repr__(self):
        return f"TangentPrior({self.skeleton.name!r}, damping={self.damping})"

    def _replace(self, variances):
        return type(self)(self.skeleton, variances, self.damping)

    def pseudo_inverse(self, theta) -> np.ndarray:
        """J⁺ at ``theta`` (N, D): (N, D, 3L), by SVD (see the module docstring for the damping)."""
        th, single = self.skeleton.check_theta(theta)
        _, J = end_effector_jacobian(self.skeleton, th)
        U, s, Vt = np.linalg.svd(J, full_matrices=False)
        keep = s > _RCOND * s[:, :1]
        inv = np.where(keep, s / (s * s + self.damping ** 2 + ~keep), 0.0)
        P = np.einsum("nki,nk,njk->nij", Vt, inv, U)
        return P[0] if single else P

    def displacement(self, theta_prev, w, backend: str = "numba") -> np.ndarray:
        """J⁺ w at ``theta_prev`` (N, D) for tangent vectors ``w`` (N, 3L): (N, D) before clipping.

        ``backend="numba"`` (default) solves the damped normal equations in a
        compiled kernel; ``"numpy"`` is the plain reference.
        """
        if backend not in ("numba", "numpy"):
            raise ArgumentError(f"backend must be 'numba' or 'numpy', got {backend!r}")
        th, single = self.skeleton.check_theta(theta_prev, "theta_prev")
        N = len(th)
        ww = np.asarray(w, dtype=np.float64).reshape(N, -1)
        if ww.shape[1] != 3 * self.skeleton.n_end_effectors:
            raise ArgumentError(f"w must have shape ({N}, {3 * self.skeleton.n_end_effectors}), got {np.shape(w)}")
        if self.damping > 0 and backend == "numba":
            # (JᵀJ + λ²I) is positive definite: one small Cholesky solve per particle
            from ._tangent_numba import damped_step
            _, J = end_effector_jacobian(self.skeleton, th)
            d = np.empty((N, self.skeleton.n_dof))
            damped_step(np.ascontiguousarray(J), np.ascontiguousarray(ww), self.damping ** 2, d)
        elif self.damping > 0:
            _, J = end_effector_jacobian(self.skeleton, th, backend="numpy")
            A = np.einsum("nid,nie->nde", J, J) + self.damping ** 2 * np.eye(J.shape[2])
            d = np.linalg.solve(A, np.einsum("nid,ni->nd", J, ww)[..., None])[..., 0]
        else:
            d = np.einsum("ndi,ni->nd", self.pseudo_inverse(th), ww)
        return d[0] if single else d

    def sample(self, theta_prev, rng: np.random.Generator, return_info: bool = False):
        """One draw per particle: ``theta_prev`` (N, D) -> (N, D), clipped to the limits (Eq. 8).

        With ``return_info`` also a dict with ``w`` (N, 3L) and ``unclipped`` (N, D) = θ_{t-1} + J⁺ w.
        """
        rng = check_rng(rng)
        th, single = check_theta_prev(self.skeleton, theta_prev)
        w = self.std * rng.standard_normal((len(th), 3 * self.skeleton.n_end_effectors))
        raw = th + self.displacement(th, w)
        theta = np.clip(raw, self.skeleton.lower, self.skeleton.upper)
        info = {"w": w, "unclipped": raw}
        self.last_info = info
        out = theta[0] if single else theta
        return (out, info) if return_info else out

    def covariance(self, theta_prev) -> np.ndarray:
        """J⁺ Σ J⁺ᵀ at ``theta_prev``: (N, D, D)."""
        P = self.pseudo_inverse(np.atleast_2d(theta_prev))
        return np.einsum("nid,d,njd->nij", P, self.variances, P)

    def logpdf(self, theta, theta_prev) -> np.ndarray:
        """log N(θ | θ_{t-1}, J⁺ Σ J⁺ᵀ), (N,), without the box's truncation (for use as a regulariser).

        Where J has lost rank the covariance is singular: the density is then that of the
        degenerate Gaussian on its support (eigenvalues below 1e-12 × the largest are left out of
        the Mahalanobis distance and of the log-determinant), so a change along a direction the
        prior never moves is not penalised.
        """
        th, single = self.skeleton.check_theta(theta, "theta")
        prev, _ = self.skeleton.check_theta(theta_prev, "theta_prev")
        if prev.shape != th.shape:
            if prev.shape[0] != 1:
                raise ArgumentError(f"theta {th.shape} and theta_prev {prev.shape} must have the same shape")
        if prev.shape[0] == 1 and th.shape[0] > 1:
            C = np.broadcast_to(self.covariance(prev), (th.shape[0],) + (th.shape[1],) * 2)
        else:
            C = self.covariance(prev)
        ev, V = np.linalg.eigh(C)
        keep = ev > 1e-12 * ev[:, -1:]
        z = np.einsum("nji,nj->ni", V, th - np.broadcast_to(prev, th.shape))
        safe = np.where(keep, ev, 1.0)
        maha = np.sum(np.where(keep, z * z / safe, 0.0), axis=1)
        logdet = np.sum(np.where(keep, np.log(safe), 0.0), axis=1)
        out = -0.5 * (maha + logdet + keep.sum(axis=1) * np.log(2 * np.pi))
        return out[0] if single else out
