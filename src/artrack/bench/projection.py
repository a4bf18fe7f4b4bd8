"""Benchmark: projected-prior sampling of N = 1500 particles (paper Eqs. 4–6).

On the tracking skeleton of ``wave-both-hands_normal_001.bvh`` (the built-in
motion when the shared data is absent) with the variances learned from it,
the 1500 particles' previous poses are the clip's fitted angles, cycled. One
set of targets x ~ N(F(θ_{t-1}), Σ) is drawn with a fixed seed and projected
by

* ``ms``: :meth:`ProjectedPrior.sample` with its default solver (``solver``:
  ``"lm-fast"``, fused Numba kernel), the time including the draw of x;
* ``exact_lm_ms``: the same with the exact ``"lm"`` solver (the paper protocol's);
* ``steepest_ms``: the same with the paper's projected steepest descent;
* ``scipy_ms``: ``scipy.optimize.least_squares(method="trf", bounds=...)``
  with the analytic Jacobian, one particle at a time, timed on the first
  ``scipy_subset`` particles and scaled to 1500. Its F and J come from a
  serial compiled kernel, so the baseline pays scipy's own cost only — the
  strictest comparison;
* ``scipy_public_api_ms``: the same loop with F and J from the public
  :func:`artrack.end_effector_jacobian`, as a user would write it (timed on
  ``scipy_public_api_subset`` particles, scaled).

Mean final objectives ‖x − F(θ)‖² (m²) are over the same particles for each
(``objective_subset`` is the default solver's on scipy's subset).
"""

from __future__ import annotations

import time

import numpy as np

from . import best_of

N_PARTICLES = 1500
SCIPY_SUBSET = 60


def _setup():
    from ..manifold.fitting import fit_angles
    from .data import bench_motion

    motion, _, clip = bench_motion()
    return motion, fit_angles(motion), clip


def _scipy_project(model, x, theta0):
    """scipy.optimize.least_squares (trf, bounds, analytic Jacobian) per particle: (objectives, seconds)."""
    from scipy.optimize import least_squares

    from ..manifold._projection_numba import ee_jacobian_one
    from ..manifold.projection import _structure

    # A serial compiled F and J for one pose: the baseline pays scipy's own cost, not ours
    # (the batched, parallel kinematics would add thread start-up to every call).
    parents, offsets, starts, stops, kind, axis, dof_joint, ee, ee_ptr, ee_dofs, _ = _structure(model)
    lo, hi = model.lower, model.upper
    D, M = model.n_dof, 3 * len(ee)
    out = np.empty(len(x))
    # compile (or load) the kernel before the clock starts
    ee_jacobian_one(np.ascontiguousarray(theta0[0], dtype=np.float64), parents, offsets, starts, stops, kind,
                    axis, dof_joint, ee, ee_ptr, ee_dofs, np.empty(M), np.empty((M, D)))
    t0 = time.perf_counter()
    for k in range(len(x)):
        cache = {}

        def both(q):
            key = q.tobytes()
            if cache.get("key") != key:  # fun and jac at the same θ share one kinematics pass
                F, J = np.empty(M), np.empty((M, D))
                ee_jacobian_one(np.ascontiguousarray(q, dtype=np.float64), parents, offsets, starts,
                                stops, kind, axis, dof_joint, ee, ee_ptr, ee_dofs, F, J)
                cache.update(key=key, F=F, J=J)
            return cache

        xk = x[k]
        res = least_squares(lambda q: both(q)["F"] - xk, theta0[k], jac=lambda q: both(q)["J"],
                            bounds=(lo, hi), method="trf")
        out[k] = 2.0 * res.cost
    return out, time.perf_counter() - t0


def _scipy_public_api(model, x, theta0):
    """The same scipy loop with F and J from artrack's public ``end_effector_jacobian``, as a user
    would write it (each call pays the batched kernel's dispatch): seconds for ``len(x)`` particles."""
    from scipy.optimize import least_squares

    from ..core.kinematics import end_effector_jacobian

    lo, hi = model.lower, model.upper
    t0 = time.perf_counter()
    for k in range(len(x)):
        xk = x[k]

        def fun(q):
            return end_effector_jacobian(model, q)[0].reshape(-1) - xk

        def jac(q):
            return end_effector_jacobian(model, q)[1]

        least_squares(fun, theta0[k], jac=jac, bounds=(lo, hi), method="trf")
    return time.perf_counter() - t0


def run() -> dict:
    from ..priors import ProjectedPrior
    from ..manifold.projection import project

    motion, fit, clip = _setup()
    model = fit.model
    prior = ProjectedPrior.from_motion(motion, model)
    steep = prior.with_solver("steepest")
    theta_prev = np.ascontiguousarray(fit.theta[np.arange(N_PARTICLES) % len(fit.theta)])

    ms = best_of(lambda: prior.sample(theta_prev, np.random.default_rng(1)), repeat=9)
    steepest_ms = best_of(lambda: steep.sample(theta_prev, np.random.default_rng(1)), repeat=3)
    x = prior.draw_targets(theta_prev, np.random.default_rng(1))
    fast = project(model, x, theta_prev, prior.solver, **prior.solver_options)
    exact_prior = prior.with_solver("lm")
    exact_ms = best_of(lambda: exact_prior.sample(theta_prev, np.random.default_rng(1)), repeat=9)
    exact = project(model, x, theta_prev, "lm", **exact_prior.solver_options)
    slow = project(model, x, theta_prev, "steepest", **steep.solver_options)
    n_sub = min(SCIPY_SUBSET, N_PARTICLES)
    scipy_obj, seconds = _scipy_project(model, x[:n_sub], theta_prev[:n_sub])
    scipy_ms = seconds / n_sub * N_PARTICLES * 1e3
    n_pub = min(20, N_PARTICLES)
    public_ms = _scipy_public_api(model, x[:n_pub], theta_prev[:n_pub]) / n_pub * N_PARTICLES * 1e3
    return {
        "clip": clip,
        "n_particles": N_PARTICLES,
        "n_dof": model.n_dof,
        "ms": ms,
        "steepest_ms": steepest_ms,
        "scipy_ms": scipy_ms,
        "scipy_subset": n_sub,
        "speedup_vs_scipy": scipy_ms / ms,
        "scipy_public_api_ms": public_ms,
        "scipy_public_api_subset": n_pub,
        "speedup_vs_scipy_public_api": public_ms / ms,
        "speedup_vs_steepest": steepest_ms / ms,
        "solver": prior.solver,
        "exact_lm_ms": exact_ms,
        "exact_lm_objective": float(exact.objective.mean()),
        "objective": float(fast.objective.mean()),
        "steepest_objective": float(slow.objective.mean()),
        "scipy_objective": float(scipy_obj.mean()),
        "objective_subset": float(fast.objective[:n_sub].mean()),
        "objective_vs_scipy": float(fast.objective[:n_sub].mean() / scipy_obj.mean() - 1.0),
        "exact_lm_objective_vs_scipy": float(exact.objective[:n_sub].mean() / scipy_obj.mean() - 1.0),
        "iterations": float(fast.iterations.mean()),
        "steepest_iterations": float(slow.iterations.mean()),
        "fit_residual_m": fit.residual_m,
    }


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(run(), indent=2))
