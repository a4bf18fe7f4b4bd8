"""A Brownian motion on the pose manifold: the prior the paper's priors approximate (its Sec. 7).

Hauberg, Sommer & Pedersen close with the remark that the projected and the
tangent prior are approximations of a Brownian motion on the manifold of
reachable poses M = F(Θ). This prior simulates that motion by a *geodesic
random walk*: one frame is k small steps, each a projected-prior step with the
variance split over the steps,

    θ^(0) = θ_{t-1};   x_j ~ N(F(θ^(j-1)), Σ / k);   θ^(j) = argmin_{l ≤ θ ≤ u} ‖x_j − F(θ)‖²   (Eq. 6)

for j = 1 … k, and θ_t = θ^(k). As k grows the walk converges to the
manifold's Brownian motion run for one frame with the spatial covariance Σ
(each step is a first-order exact projected Gaussian; their sum follows the
curvature of M instead of a single chord across it). With ``steps=1`` it *is*
the projected prior: the same draws from the same ``rng`` give the same poses
bit for bit (tested). The spread of the end-effectors after t frames grows like
√t, as a Brownian motion's (tested, for small steps away from the limits).

Cost: k projections a frame (each warm-started at the previous sub-step's
pose, so every one is short). The variances (3L,) are learned as the
projected prior's (:mod:`._spatial`).
"""

from __future__ import annotations

import numpy as np

from ..core.skeleton import Skeleton
from .base import check_rng, check_theta_prev
from .projected import DEFAULT_SOLVER, ProjectedPrior
from ..errors import ArgumentError

__all__ = ["BrownianPrior", "DEFAULT_STEPS"]

#: sub-steps a frame: enough for the walk to bend with the manifold on the shared clips' frame-to-frame
#: motion (a few cm), few enough to cost a small multiple of one projection
DEFAULT_STEPS = 4


class BrownianPrior(ProjectedPrior):
    """Geodesic random walk on the pose manifold: ``steps`` projected steps of variance Σ/steps a frame.

    Parameters
    ----------
    skeleton : the tracking skeleton
    variances : (3L,) variances of the one-frame change of every end-effector coordinate, m²
    steps : k ≥ 1, sub-steps a frame (1 = the projected prior)
    solver, backend, solver_options : as :class:`~.projected.ProjectedPrior`
    """

    name = "brownian"

    def __init__(self, skeleton: Skeleton, variances, solver: str = DEFAULT_SOLVER, backend: str = "numba", *,
                 steps: int = DEFAULT_STEPS, **solver_options):
        if isinstance(steps, bool) or int(steps) != steps or steps < 1:
            raise ArgumentError(f"steps must be a positive integer, got {steps!r}")
        super().__init__(skeleton, variances, solver, backend, **solver_options)
        self.steps = int(steps)

    @property
    def step_std(self):
        """Each sub-step's std: the variance Σ / k, so k independent steps add up to Σ to first order
        (derived from ``std``, so a per-particle ``std`` (N, 3L) gives per-particle sub-steps)."""
        return self.std / np.sqrt(self.steps)

    def __repr__(self):
        return f"BrownianPrior({self.skeleton.name!r}, steps={self.steps}, solver={self.solver!r})"

    def _replace(self, variances):
        return type(self)(self.skeleton, variances, self.solver, self.backend, steps=self.steps,
                          **self.solver_options)

    def with_solver(self, solver: str, **solver_options) -> BrownianPrior:
        return type(self)(self.skeleton, self.variances, solver, self.backend, steps=self.steps,
                          **solver_options)

    def _walk(self, th, rng, want_positions: bool):
        info = None
        for _ in range(self.steps):
            info = self._draw_and_project(th, self.step_std, rng, want_positions)
            th = info.theta
        return info

    def sample(self, theta_prev, rng: np.random.Generator, return_info: bool = False):
        """One k-step walk per particle: ``theta_prev`` (N, D) -> (N, D), inside the limits.

        With ``return_info`` also the last sub-step's :class:`~artrack.manifold.projection.ProjectionResult`.
        """
        rng = check_rng(rng)
        th, single = check_theta_prev(self.skeleton, theta_prev)
        info = self._walk(th, rng, False)
        self.last_info = info
        out = info.theta[0] if single else info.theta
        return (out, info) if return_info else out

    def sample_positions(self, theta_prev, rng: np.random.Generator):
        """``(theta (N, D), positions (N, J, 3))``: a :meth:`sample` and the forward kinematics of its
        poses, which the last projection computed already (the filter weighs them without FK)."""
        rng = check_rng(rng)
        th, _ = check_theta_prev(self.skeleton, theta_prev)
        info = self._walk(th, rng, True)
        self.last_info = info
        return info.theta, info.positions
