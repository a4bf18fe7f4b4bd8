"""The projected prior (paper Eqs. 4–6): a Gaussian in space, projected onto the reachable poses.

x ~ N(F(θ_{t-1}), Σ) in R^{3L}, then θ_t = argmin ‖x − F(θ)‖² subject to
l ≤ θ ≤ u, started at θ_{t-1} (:func:`artrack.manifold.projection.project`). The
spatial spread is set directly per end-effector coordinate, so hands need
not vary more than elbows, unlike the angular prior.
"""

from __future__ import annotations

import numpy as np

from ..core.kinematics import end_effector_positions
from ..manifold.projection import SOLVERS, project_offsets
from ..manifold.projection import solver_options as _checked_options
from ..core.skeleton import Skeleton
from ._spatial import SpatialLearning
from .base import FirstOrderPrior, check_rng, check_skeleton, check_theta_prev, check_variances
from ..errors import ArgumentError

__all__ = ["ProjectedPrior", "PRIOR_OPTIONS", "DEFAULT_SOLVER"]

#: The prior's solver tolerances, looser than :func:`~artrack.manifold.projection.project`'s defaults: a
#: sample is a random draw, so it needs the projection to ~0.1 mm, not to rounding. gtol = 1e-4
#: on ‖P(θ − ∇f) − θ‖_∞ (∇f = −2Jᵀr) leaves at most 0.05 mm of residual along the motion of any
#: DoF with a 1 m lever; the LM solver gets there in 2–3 iterations from θ_{t-1}. ``"lm-fast"``
#: applies ftol to the decrease its model predicts for the next step: it stops when no step is
#: expected to lower f by more than 1 % — the accuracy the paper's time claim is held to (issue 12:
#: the objective within 1 % of scipy's). The objective then stays within that 1 % of a tight solve's, and
#: the tracking error is the same to the seeds' spread (docs/benchmarks.md, "The paper's running-time claim
#: holds with the fast solver"). ``"lm"`` keeps ftol on the actual decrease.
PRIOR_OPTIONS = {"lm": dict(gtol=1e-4, ftol=1e-6), "steepest": dict(gtol=1e-4, ftol=1e-6),
                 "lm-fast": dict(gtol=1e-4, ftol=1e-2)}

#: The default solver: the fast bounded LM. The paper protocol of the sweep pins the exact ``"lm"``,
#: whose iterates its recorded rows reproduce bit for bit.
DEFAULT_SOLVER = "lm-fast"


class ProjectedPrior(FirstOrderPrior, SpatialLearning):
    """Spatial Gaussian projected onto the skeleton's manifold.

    Parameters
    ----------
    skeleton : the tracking skeleton
    variances : (3L,) variances of the one-frame change of every end-effector coordinate, m²
        (rows ordered (end-effector, xyz))
    solver : "lm-fast" (bounded Levenberg–Marquardt with one factorisation, default), "lm" (the exact
        bounded LM of earlier versions) or "steepest" (the paper's)
    backend : "numba" (default) or "numpy"
    solver_options : overrides of :data:`PRIOR_OPTIONS` / :data:`artrack.manifold.projection.DEFAULTS`
        (``max_iter``, ``gtol``, ...)

    After each :meth:`sample`, ``last_info`` holds the :class:`~artrack.manifold.projection.ProjectionResult`
    (per-particle iterations and final objectives).
    """

    name = "projected"

    def __init__(self, skeleton: Skeleton, variances, solver: str = DEFAULT_SOLVER, backend: str = "numba",
                 **solver_options):
        if solver not in SOLVERS:
            raise ArgumentError(f"solver must be one of {SOLVERS}, got {solver!r}")
        if backend not in ("numba", "numpy"):
            raise ArgumentError(f"backend must be 'numba' or 'numpy', got {backend!r}")
        # the solver's own check, now rather than at the first sample
        _checked_options(solver, {**PRIOR_OPTIONS[solver], **solver_options})
        self.skeleton = check_skeleton(skeleton)
        self.variances = check_variances(variances, 3 * skeleton.n_end_effectors)
        self.std = np.sqrt(self.variances)
        self.solver = solver
        self.backend = backend
        self.solver_options = {**PRIOR_OPTIONS[solver], **solver_options}
        self.last_info = None

    def __repr__(self):
        return f"ProjectedPrior({self.skeleton.name!r}, solver={self.solver!r})"

    def _replace(self, variances):
        return type(self)(self.skeleton, variances, self.solver, self.backend, **self.solver_options)

    def with_solver(self, solver: str, **solver_options) -> ProjectedPrior:
        return type(self)(self.skeleton, self.variances, solver, self.backend, **solver_options)

    def _targets_mean(self, th) -> np.ndarray:
        """F(θ) flattened, (N, 3L) metres, for poses already checked."""
        return end_effector_positions(self.skeleton, th).reshape(len(th), -1)

    def draw_targets(self, theta_prev, rng: np.random.Generator) -> np.ndarray:
        """x ~ N(F(θ_{t-1}), Σ): (N, 3L) spatial targets, metres."""
        rng = check_rng(rng)
        th, _ = check_theta_prev(self.skeleton, theta_prev)
        F = self._targets_mean(th)
        return F + self.std * rng.standard_normal(F.shape)

    def _draw_and_project(self, th, std, rng, want_positions: bool):
        """x ~ N(F(θ), diag(std²)) drawn from ``rng`` as :meth:`draw_targets` draws it, and projected:
        the :class:`~artrack.manifold.projection.ProjectionResult`."""
        z = rng.standard_normal((len(th), 3 * self.skeleton.n_end_effectors))
        _, info = project_offsets(self.skeleton, th, std, z, self.solver, backend=self.backend,
                                  want_positions=want_positions, **self.solver_options)
        return info

    def sample(self, theta_prev, rng: np.random.Generator, return_info: bool = False):
        """One draw per particle: ``theta_prev`` (N, D) -> (N, D), inside the limits.

        With ``return_info`` also the :class:`~artrack.manifold.projection.ProjectionResult`.
        """
        rng = check_rng(rng)
        th, single = check_theta_prev(self.skeleton, theta_prev)
        info = self._draw_and_project(th, self.std, rng, False)
        self.last_info = info
        out = info.theta[0] if single else info.theta
        return (out, info) if return_info else out

    def sample_positions(self, theta_prev, rng: np.random.Generator):
        """``(theta (N, D), positions (N, J, 3))``: the same draw as :meth:`sample` (same ``rng``
        stream, same poses) and every point's position at it, which the projection computed already:
        the particle filter weighs these instead of running forward kinematics again."""
        rng = check_rng(rng)
        th, _ = check_theta_prev(self.skeleton, theta_prev)
        info = self._draw_and_project(th, self.std, rng, True)
        self.last_info = info
        return info.theta, info.positions
