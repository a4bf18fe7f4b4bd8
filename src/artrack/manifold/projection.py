"""Projection onto the pose manifold: θ = argmin ‖x − F(θ)‖² subject to l ≤ θ ≤ u (paper Eq. 6).

The projected prior (Sec. 3) draws a point x ∈ R^{3L} near the current
end-effector positions and maps it back onto the set of poses the skeleton can
reach, M = F(Θ), by this bounded non-linear least-squares problem, started at
θ_{t-1}. Three solvers, chosen by name:

``"lm"`` (default)
    Levenberg–Marquardt with an ε-active set for the bounds (Bertsekas'
    projected Newton idea). At θ, with r = x − F(θ), g = Jᵀr (= −∇f/2) and
    H = JᵀJ: the DoFs within ε of a bound whose gradient pushes them out are
    held fixed (ε = min(``eps_active``, w), w the projected-gradient norm
    below); the others take the damped Gauss–Newton step
    (H + λ diag(diag H + dmin)) δ = g, and the trial pose is clip(θ + δ).
    A trial that lowers f is accepted and λ is scaled by Nielsen's
    max(1/3, 1 − (2ρ − 1)³) (ρ = actual / predicted decrease; floor 1e-9), so
    a poor model (a near-singular twist, say) raises the damping; otherwise
    λ ← 10 λ and the next trial is shorter and turns toward the (scaled)
    projected gradient, which is a descent direction, so f never increases.
    Marquardt's diag(H) scaling makes λ unit-free across metres and radians;
    ``dmin`` = 1e-6 keeps the matrix definite where a column of J vanishes
    (a straight arm's twist).
``"steepest"``
    The paper's projected steepest descent: θ(a) = clip(θ + a g), with an
    Armijo test along the projection arc, f(θ(a)) ≤ f(θ) − 2σ gᵀ(θ(a) − θ)
    (σ = 1e-4), trying a = 2·(last accepted step) and halving up to
    ``max_backtrack`` times. Kept as the reference for the fast solver.
``"lm-fast"``
    The ``"lm"`` problem, rules and tolerances with one factorisation of JᵀJ
    where ``"lm"`` makes one an iteration (chord steps, a stop on the
    predicted decrease, start work shared by copies of a particle):
    :mod:`artrack.manifold.projection_fast`. The projected prior's default;
    ``"lm"`` stays as it was, bit for bit, for the sweep's paper protocol.

Both stop when the projected gradient w = ‖P(θ − ∇f) − θ‖_∞ ≤ ``gtol``
(first-order optimality with bounds), when an accepted step lowers f by no
more than ``ftol``·f, or when no decrease is found; and after ``max_iter``
trials (counted in ``iterations``). Every iterate is clipped into the box, so
the result is always within the limits.

Each solver has a plain NumPy batched reference (``backend="numpy"``, all
particles advanced in lock-step with masks) and a fused Numba kernel
(``backend="numba"``, default) in :mod:`artrack.manifold._projection_numba`; tests
check they agree.

The objective reported is f = ‖x − F(θ)‖², in m², per particle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.kinematics import end_effector_jacobian
from ..core.skeleton import Skeleton
from ..errors import ArgumentError
from .structure import _structure

__all__ = ["project", "project_offsets", "ProjectionResult", "SOLVERS", "DEFAULTS", "projected_gradient",
           "solver_options"]

SOLVERS = ("lm", "steepest", "lm-fast")

#: default options per solver
DEFAULTS = {
    "lm": dict(max_iter=30, gtol=1e-9, ftol=1e-10, lam0=1e-3, dmin=1e-6, eps_active=1e-4),
    "steepest": dict(max_iter=500, gtol=1e-9, ftol=1e-12, alpha0=0.5, sigma=1e-4, max_backtrack=60),
    "lm-fast": dict(max_iter=30, gtol=1e-9, ftol=1e-10, lam0=1e-3, dmin=1e-6, eps_active=1e-4, chord_ratio=0.1),
}


@dataclass(frozen=True)
class ProjectionResult:
    """Result of :func:`project` for N particles.

    Attributes
    ----------
    theta : (N, D) solutions, inside the box
    objective : (N,) final ‖x − F(θ)‖², m²
    iterations : (N,) int, trials (linear solves or line searches) used
    converged : (N,) bool, stopped by a tolerance rather than ``max_iter``
    positions : (N, J, 3) metres, every point of the skeleton at ``theta`` — only when
        :func:`project` was asked ``want_positions=True`` (else None)
    """

    theta: np.ndarray
    objective: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray
    positions: np.ndarray | None = None


def _check_x(skeleton: Skeleton, x, N: int) -> np.ndarray:
    L = skeleton.n_end_effectors
    arr = np.asarray(x, dtype=np.float64)
    if arr.shape in ((N, L, 3), (N, 3 * L)):
        arr = arr.reshape(N, 3 * L)
    elif N == 1 and arr.shape in ((L, 3), (3 * L,)):
        arr = arr.reshape(1, 3 * L)
    else:
        raise ArgumentError(f"x must have shape ({N}, {L}, 3) or ({N}, {3 * L}) to match theta0, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ArgumentError("x contains non-finite values")
    return np.ascontiguousarray(arr)


def solver_options(method: str, overrides: dict) -> dict:
    """:data:`DEFAULTS` of ``method`` with ``overrides`` (None values ignored); ``ValueError`` for an
    unknown solver or option or an impossible value."""
    if method not in SOLVERS:
        raise ArgumentError(f"method must be one of {SOLVERS}, got {method!r}")
    opts = dict(DEFAULTS[method])
    for k, v in overrides.items():
        if v is None:
            continue
        if k not in opts:
            raise ArgumentError(f"unknown option {k!r} for solver {method!r}; options: {sorted(opts)}")
        opts[k] = v
    if int(opts["max_iter"]) < 0:
        raise ArgumentError(f"max_iter must be >= 0, got {opts['max_iter']}")
    for k in ("gtol", "ftol"):
        if not opts[k] >= 0:
            raise ArgumentError(f"{k} must be >= 0, got {opts[k]}")
    return opts


def project(skeleton: Skeleton, x, theta0, method: str = "lm", *, backend: str = "numba",
            want_positions: bool = False, **options) -> ProjectionResult:
    """Project points x onto the skeleton's reachable end-effector positions.

    Solves θ = argmin ‖x − F(θ)‖² subject to ``skeleton.lower`` ≤ θ ≤ ``skeleton.upper``
    for every particle, started at ``theta0`` (clipped into the box).

    Parameters
    ----------
    x : (N, L, 3) or (N, 3L) target end-effector positions, metres
    theta0 : (N, D) starting poses (θ_{t-1} for the projected prior)
    method : "lm" (bounded Levenberg–Marquardt, default), "lm-fast" (:mod:`.projection_fast`) or
        "steepest" (the paper's)
    backend : "numba" (fused kernel, default) or "numpy" (batched reference)
    want_positions : also return every point's position (N, J, 3) at the solution. The LM kernel
        keeps the forward kinematics of its last accepted iterate, so the particle filter can weigh
        the particles without computing it again; the other paths compute it afterwards.
    options : override :data:`DEFAULTS` (``max_iter``, ``gtol``, ``ftol``, ...)

    Returns
    -------
    :class:`ProjectionResult`
    """
    if not isinstance(skeleton, Skeleton):
        raise TypeError(f"expected a Skeleton, got {type(skeleton).__name__}")
    th0, _ = skeleton.check_theta(theta0, "theta0")
    N, D = th0.shape
    xx = _check_x(skeleton, x, N)
    opts = solver_options(method, options)
    th0 = np.ascontiguousarray(np.clip(th0, skeleton.lower, skeleton.upper))
    if method == "lm-fast":
        return _project_fast(skeleton, xx, th0, opts, backend, want_positions)
    if backend == "numpy":
        fn = _lm_reference if method == "lm" else _steepest_reference
        return _with_positions(skeleton, fn(skeleton, xx, th0, **opts), want_positions, "numpy")
    if backend != "numba":
        raise ArgumentError(f"backend must be 'numba' or 'numpy', got {backend!r}")
    from . import _projection_numba as kern

    s = _structure(skeleton)
    lo = np.ascontiguousarray(skeleton.lower)
    hi = np.ascontiguousarray(skeleton.upper)
    theta = np.empty((N, D))
    f = np.empty(N)
    it = np.empty(N, dtype=np.int64)
    conv = np.empty(N, dtype=np.bool_)
    if method == "lm":
        pos = np.empty((N if want_positions else 1, skeleton.n_joints, 3))
        kern.lm_kernel(xx, th0, lo, hi, *s, int(opts["max_iter"]), float(opts["gtol"]), float(opts["ftol"]),
                       float(opts["lam0"]), float(opts["dmin"]), float(opts["eps_active"]),
                       theta, f, it, conv, bool(want_positions), pos)
        return ProjectionResult(theta, f, it, conv, pos if want_positions else None)
    kern.steepest_kernel(xx, th0, lo, hi, *s, int(opts["max_iter"]), float(opts["gtol"]),
                         float(opts["ftol"]), float(opts["alpha0"]), float(opts["sigma"]),
                         int(opts["max_backtrack"]), theta, f, it, conv)
    return _with_positions(skeleton, ProjectionResult(theta, f, it, conv), want_positions, "numba")


def project_offsets(skeleton: Skeleton, theta0, std, z, method: str = "lm", *, backend: str = "numba",
                    want_positions: bool = False, **options):
    """:func:`project` of the targets x = F(θ0) + std ⊙ z: ``(x (N, 3L), ProjectionResult)``.

    The projected prior's draw (paper Eq. 5) with the standard normals ``z`` (N, 3L) given and ``std``
    (3L,) metres, or (N, 3L) for a spread of each particle's own (the per-limb prior). x is rounded as
    NumPy's ``F + std * z``, whichever solver; ``"lm-fast"`` forms it inside its kernel from the forward
    kinematics at θ0 that its first step needs anyway.
    """
    if not isinstance(skeleton, Skeleton):
        raise TypeError(f"expected a Skeleton, got {type(skeleton).__name__}")
    th0, _ = skeleton.check_theta(theta0, "theta0")
    N = len(th0)
    L3 = 3 * skeleton.n_end_effectors
    std = np.asarray(std, dtype=np.float64)
    z = np.asarray(z, dtype=np.float64)
    if std.shape not in ((L3,), (N, L3)) or z.shape != (N, L3):
        raise ArgumentError(f"std must have shape ({L3},) or ({N}, {L3}) and z ({N}, {L3}), got {std.shape} "
                            f"and {z.shape}")
    if std.ndim == 2:  # one spread a particle: the kernel takes one std, and 1 · (std ⊙ z) is exact
        std, z = np.ones(L3), std * z
    inside = np.all((th0 >= skeleton.lower) & (th0 <= skeleton.upper))
    if method == "lm-fast" and backend == "numba" and inside and np.all(np.isfinite(z)):
        from .projection_fast import solve_fast

        opts = solver_options(method, options)
        theta, f, it, conv, pos, x = solve_fast(skeleton, None, np.ascontiguousarray(th0), opts,
                                                want_positions, std=std, z=z)
        return x, ProjectionResult(theta, f, it, conv, pos)
    from ..core.kinematics import end_effector_positions

    x = end_effector_positions(skeleton, th0).reshape(N, -1) + std * z
    return x, project(skeleton, x, th0, method, backend=backend, want_positions=want_positions, **options)


def _project_fast(skeleton, x, th0, opts, backend, want_positions) -> ProjectionResult:
    """``"lm-fast"`` (:mod:`artrack.manifold.projection_fast`) on checked inputs, θ0 in the box."""
    from .projection_fast import _lm_fast_reference, solve_fast

    if backend == "numpy":
        return _with_positions(skeleton, ProjectionResult(*_lm_fast_reference(skeleton, x, th0, **opts)),
                               want_positions, "numpy")
    if backend != "numba":
        raise ArgumentError(f"backend must be 'numba' or 'numpy', got {backend!r}")
    theta, f, it, conv, pos, _ = solve_fast(skeleton, x, th0, opts, want_positions)
    return ProjectionResult(theta, f, it, conv, pos)


def _with_positions(skeleton, res: ProjectionResult, want: bool, backend: str) -> ProjectionResult:
    """``res`` with the forward kinematics of its poses when ``want`` (the plain reference path)."""
    if not want:
        return res
    from dataclasses import replace

    from ..core.kinematics import forward_kinematics

    return replace(res, positions=forward_kinematics(skeleton, res.theta, backend=backend))


def projected_gradient(skeleton: Skeleton, x, theta) -> np.ndarray:
    """P(θ − ∇f) − θ for f = ‖x − F(θ)‖², (N, D): zero at a first-order solution of the bounded problem."""
    th, _ = skeleton.check_theta(theta)
    xx = _check_x(skeleton, x, th.shape[0])
    _, g, _ = _evaluate(skeleton, xx, th, want_h=False)
    return np.clip(th + 2.0 * g, skeleton.lower, skeleton.upper) - th


# --------------------------------------------------------------------------- references
def _evaluate(skeleton, x, theta, want_h=True):
    """f (N,), g = Jᵀ(x − F) (N, D) and H = JᵀJ (N, D, D) with the NumPy kinematics."""
    F, Jac = end_effector_jacobian(skeleton, theta, backend="numpy")
    r = x - F.reshape(len(theta), -1)
    f = np.einsum("ni,ni->n", r, r)
    g = np.einsum("nid,ni->nd", Jac, r)
    H = np.einsum("nid,nie->nde", Jac, Jac) if want_h else None
    return f, g, H


def _pg_norm(theta, g, lo, hi):
    return np.max(np.abs(np.clip(theta + 2.0 * g, lo, hi) - theta), axis=1, initial=0.0)


def _still_running(run, conv, it, max_iter, theta, g, lo, hi, gtol):
    """The lock-step solvers' stopping test, in place on ``run`` and ``conv``.

    Particles out of iterations stop unconverged; those whose projected-gradient
    norm is within ``gtol`` stop converged. Returns the indices still running
    and their projected-gradient norms.
    """
    run &= it < max_iter
    idx = np.flatnonzero(run)
    w = _pg_norm(theta[idx], g[idx], lo, hi)
    done = w <= gtol
    conv[idx[done]] = True
    run[idx[done]] = False
    return idx[~done], w[~done]


def _lockstep_start(skeleton, x, theta0, want_h):
    """The lock-step solvers' state at θ0: θ, f, g, H (None without ``want_h``), iterations, converged, running."""
    N = len(theta0)
    theta = theta0.copy()
    f, g, H = _evaluate(skeleton, x, theta, want_h=want_h)
    return theta, f, g, H, np.zeros(N, dtype=np.int64), np.zeros(N, dtype=bool), np.ones(N, dtype=bool)


def _lm_reference(skeleton, x, theta0, *, max_iter, gtol, ftol, lam0, dmin, eps_active):
    """Bounded Levenberg–Marquardt, all particles in lock-step (see the module docstring)."""
    lo, hi = skeleton.lower, skeleton.upper
    theta, f, g, H, it, conv, run = _lockstep_start(skeleton, x, theta0, want_h=True)
    lam = np.full(len(theta0), float(lam0))
    while True:
        idx, w = _still_running(run, conv, it, max_iter, theta, g, lo, hi, gtol)
        if idx.size == 0:
            break
        th, gi, Hi = theta[idx], g[idx], H[idx]
        eps = np.minimum(eps_active, w)[:, None]
        active = ((th <= lo + eps) & (gi < 0)) | ((th >= hi - eps) & (gi > 0))
        it[idx] += 1
        step = _bounded_step_reference(th, Hi, gi, active, lo, hi, lam[idx], dmin)
        th2 = np.clip(th + step, lo, hi)
        f2, g2, H2 = _evaluate(skeleton, x[idx], th2)
        acc = f2 < f[idx]
        a_idx, r_idx = idx[acc], idx[~acc]
        d = th2[acc] - th[acc]
        pred = 2.0 * np.einsum("nd,nd->n", gi[acc], d) - np.einsum("nd,nde,ne->n", d, Hi[acc], d)
        rho = np.where(pred > 0, (f[a_idx] - f2[acc]) / np.where(pred > 0, pred, 1.0), 0.0)
        small = (f[a_idx] - f2[acc]) <= ftol * f[a_idx]
        theta[a_idx], f[a_idx], g[a_idx], H[a_idx] = th2[acc], f2[acc], g2[acc], H2[acc]
        lam[a_idx] = np.maximum(lam[a_idx] * np.maximum(1.0 - (2.0 * rho - 1.0) ** 3, 1.0 / 3.0), 1e-9)
        conv[a_idx[small]] = True
        run[a_idx[small]] = False
        lam[r_idx] *= 10.0
        stuck = r_idx[lam[r_idx] > 1e10]
        conv[stuck] = True
        run[stuck] = False
    return ProjectionResult(theta, f, it, conv)


def _bounded_step_reference(th, H, g, active, lo, hi, lam, dmin):
    """Batched :func:`artrack.manifold._projection_numba._bounded_step`: (n, D) steps."""
    n, D = th.shape
    eye = np.eye(D, dtype=bool)
    diag = np.diagonal(H, axis1=1, axis2=2)
    A0 = H + (lam[:, None] * (diag + dmin))[:, :, None] * eye
    fixed = active.copy()
    dfix = np.zeros((n, D))
    todo = np.ones(n, dtype=bool)
    step = np.zeros((n, D))
    for _ in range(D + 1):
        t = np.flatnonzero(todo)
        if t.size == 0:
            break
        fx = fixed[t]
        # fixed DoFs: identity rows/columns and their prescribed displacement; the free rows
        # carry the fixed displacements' coupling on the right-hand side
        A = np.where(fx[:, :, None] | fx[:, None, :], eye, A0[t])
        coupling = np.einsum("nij,nj->ni", H[t], np.where(fx, dfix[t], 0.0))
        b = np.where(fx, dfix[t], g[t] - coupling)
        s = np.linalg.solve(A, b[..., None])[..., 0]
        step[t] = s
        v = th[t] + s
        below = ~fx & (v < lo)
        above = ~fx & (v > hi)
        dfix[t] = np.where(below, lo - th[t], np.where(above, hi - th[t], dfix[t]))
        fixed[t] = fx | below | above
        todo[t] = np.any(below | above, axis=1)
    return step


def _steepest_reference(skeleton, x, theta0, *, max_iter, gtol, ftol, alpha0, sigma, max_backtrack):
    """Projected steepest descent with Armijo backtracking, all particles in lock-step."""
    lo, hi = skeleton.lower, skeleton.upper
    theta, f, g, _, it, conv, run = _lockstep_start(skeleton, x, theta0, want_h=False)
    alpha = np.full(len(theta0), float(alpha0))
    while True:
        idx, _ = _still_running(run, conv, it, max_iter, theta, g, lo, hi, gtol)
        if idx.size == 0:
            break
        it[idx] += 1
        a = 2.0 * alpha[idx]
        pending = np.ones(idx.size, dtype=bool)
        th2 = theta[idx].copy()
        f2 = f[idx].copy()
        g2 = g[idx].copy()
        for _ in range(max_backtrack):
            p = np.flatnonzero(pending)
            if p.size == 0:
                break
            q = idx[p]
            cand = np.clip(theta[q] + a[p, None] * g[q], lo, hi)
            dec = np.einsum("nd,nd->n", g[q], cand - theta[q])
            fc, gc, _ = _evaluate(skeleton, x[q], cand, want_h=False)
            ok = fc <= f[q] - 2.0 * sigma * dec
            th2[p[ok]], f2[p[ok]], g2[p[ok]] = cand[ok], fc[ok], gc[ok]
            pending[p[ok]] = False
            a[p[~ok]] *= 0.5
        # particles whose line search failed are stationary to rounding
        failed = idx[pending]
        conv[failed] = True
        run[failed] = False
        acc = ~pending
        ai = idx[acc]
        small = (f[ai] - f2[acc]) <= ftol * f[ai]
        theta[ai], f[ai], g[ai], alpha[ai] = th2[acc], f2[acc], g2[acc], a[acc]
        conv[ai[small]] = True
        run[ai[small]] = False
    return ProjectionResult(theta, f, it, conv)
