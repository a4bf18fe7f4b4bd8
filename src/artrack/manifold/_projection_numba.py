"""Compiled projection onto the skeleton's pose manifold (Numba, parallel over particles).

Same algorithms, step for step, as the NumPy references in
:mod:`artrack.manifold.projection` (tests compare them). Each particle's whole solve —
forward kinematics, the end-effector Jacobian, JᵀJ, the bounded step, the
acceptance test — runs inside one ``prange`` iteration, so nothing but the
final pose leaves the core's cache. The Jacobian is never stored densely: an
end-effector depends only on the DoFs above it in the tree (a wrist on 13 of
28), so JᵀJ and Jᵀr are accumulated from each end-effector's short list of
columns (``ee_ptr``/``ee_dofs``), about a sixth of the dense cost.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..core._kinematics_numba import fk_one, jacobian_column
from ..core._linalg_numba import cholesky_lower, cholesky_solve

# Reassociation lets LLVM vectorise the dot products; "nnan"/"ninf" must stay off because the
# box limits are ±inf for the root (comparisons against them must stay exact).
_FAST = {"nsz", "arcp", "contract", "afn", "reassoc"}


@njit(cache=True, boundscheck=False, inline="always")
def _clip(v, lo, hi):
    """v clamped into [lo, hi] (the box; ±inf bounds compare exactly)."""
    return lo if v < lo else (hi if v > hi else v)


@njit(cache=True, boundscheck=False, inline="always")
def _fk_scratch(J, D):
    """:func:`fk_one`'s buffers for one pose: positions (J, 3), frames (J, 3, 3), world DoF axes (D, 3)."""
    return np.empty((J, 3)), np.empty((J, 3, 3)), np.empty((D, 3))


@njit(cache=True, boundscheck=False, fastmath=False)
def _fk_exact(th, parents, offsets, starts, stops, kind, axis, pos, R, waxis):
    """:func:`fk_one` compiled without fast-math (as :func:`artrack.forward_kinematics` is)."""
    fk_one(th, parents, offsets, starts, stops, kind, axis, pos, R, waxis)


@njit(cache=True, boundscheck=False, inline="always")
def _start(theta0_k, lo, hi, th):
    """th <- the starting pose θ0 clamped into the box."""
    for n in range(th.shape[0]):
        th[n] = _clip(theta0_k[n], lo[n], hi[n])


@njit(cache=True, boundscheck=False, inline="always")
def _store(k, th, f, it, conv, theta_out, f_out, it_out, conv_out):
    """Write particle k's solution, objective, iteration count and convergence flag."""
    for n in range(th.shape[0]):
        theta_out[k, n] = th[n]
    f_out[k] = f
    it_out[k] = it
    conv_out[k] = conv


@njit(cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST, inline="always")
def add_jtj_lower(H, cb, idx, q0, q1):
    """H[idx[a], idx[b]] += cb[a] · cb[b] for b <= a: one end-effector's columns ``cb`` (its DoFs
    idx[q0:q1], ascending) added to the lower triangle of JᵀJ. Shared by the exact and the fast kernel."""
    for a in range(q1 - q0):
        pa = idx[q0 + a]
        a0 = cb[a, 0]
        a1 = cb[a, 1]
        a2 = cb[a, 2]
        for b in range(a + 1):
            H[pa, idx[q0 + b]] += a0 * cb[b, 0] + a1 * cb[b, 1] + a2 * cb[b, 2]


@njit(cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST)
def _evaluate(th, x, parents, offsets, starts, stops, kind, axis, dof_joint, ee, ee_ptr, ee_dofs,
              mode, pos, R, waxis, cb, H, g):
    """f = ‖x − F(θ)‖²; mode >= 1 also g = Jᵀ(x − F), mode 2 also the lower triangle of H = JᵀJ."""
    fk_one(th, parents, offsets, starts, stops, kind, axis, pos, R, waxis)
    D = th.shape[0]
    if mode >= 1:
        for n in range(D):
            g[n] = 0.0
    if mode == 2:
        for a in range(D):
            for b in range(a + 1):
                H[a, b] = 0.0
    f = 0.0
    L = ee.shape[0]
    for l in range(L):
        i = ee[l]
        r0 = x[3 * l] - pos[i, 0]
        r1 = x[3 * l + 1] - pos[i, 1]
        r2 = x[3 * l + 2] - pos[i, 2]
        f += r0 * r0 + r1 * r1 + r2 * r2
        if mode == 0:
            continue
        q0 = ee_ptr[l]
        q1 = ee_ptr[l + 1]
        for q in range(q0, q1):
            n = ee_dofs[q]
            c0, c1, c2 = jacobian_column(n, i, kind, dof_joint, waxis, pos)
            cb[q - q0, 0] = c0
            cb[q - q0, 1] = c1
            cb[q - q0, 2] = c2
            g[n] += c0 * r0 + c1 * r1 + c2 * r2
        if mode == 2:
            # ee_dofs is ascending, so (na, nb) with b <= a lands in the lower triangle
            add_jtj_lower(H, cb, ee_dofs, q0, q1)
    return f


@njit(cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST)
def _projected_gradient_norm(th, g, lo, hi):
    """‖P(θ − ∇f) − θ‖_∞ with ∇f = −2g: zero exactly at a first-order point of the bounded problem."""
    w = 0.0
    for n in range(th.shape[0]):
        v = th[n] + 2.0 * g[n]
        if v < lo[n]:
            v = lo[n]
        elif v > hi[n]:
            v = hi[n]
        d = abs(v - th[n])
        if d > w:
            w = d
    return w


@njit(cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST)
def _damped_solve(H, g, fixed, dfix, lam, dmin, A, y, out):
    """Solve (H + λ diag(diag H + dmin)) δ = g for the free DoFs, δ = dfix on the fixed ones, by Cholesky.

    H holds its lower triangle. Overwrites the lower triangle of A. Returns False when the reduced
    matrix is not positive definite.
    """
    D = g.shape[0]
    for a in range(D):
        for b in range(a + 1):
            if fixed[a] or fixed[b]:
                A[a, b] = 1.0 if a == b else 0.0
            else:
                A[a, b] = H[a, b]
        if not fixed[a]:
            A[a, a] += lam * (H[a, a] + dmin)
    if not cholesky_lower(A):
        return False
    # right-hand side (into out): the fixed DoFs' prescribed displacements, and for the free
    # DoFs g minus the coupling of those displacements
    for i in range(D):
        if fixed[i]:
            out[i] = dfix[i]
        else:
            s = g[i]
            for j in range(D):
                if fixed[j] and dfix[j] != 0.0:
                    s -= (H[i, j] if j <= i else H[j, i]) * dfix[j]
            out[i] = s
    cholesky_solve(A, out, y, out)
    return True


@njit(cache=True, boundscheck=False, inline="always")
def clamp_crossed(th, step, lo, hi, fixed, dfix) -> bool:
    """Clamp every free DoF whose ``th + step`` leaves the box [lo, hi] to the bound it crosses (fixed,
    with that displacement in ``dfix``); True when one did (the free rest must then be solved again)."""
    crossed = False
    for n in range(th.shape[0]):
        if fixed[n]:
            continue
        v = th[n] + step[n]
        if v < lo[n]:
            fixed[n] = True
            dfix[n] = lo[n] - th[n]
            crossed = True
        elif v > hi[n]:
            fixed[n] = True
            dfix[n] = hi[n] - th[n]
            crossed = True
    return crossed


@njit(cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST)
def _bounded_step(th, H, g, active, lo, hi, lam, dmin, fixed, dfix, A, y, out):
    """The bounded Gauss–Newton/LM step: ε-active DoFs stay, free DoFs whose step would leave the box
    are clamped to the bound they cross and the rest re-solved, until no free DoF crosses."""
    D = th.shape[0]
    for n in range(D):
        fixed[n] = active[n]
        dfix[n] = 0.0
    for _ in range(D + 1):
        if not _damped_solve(H, g, fixed, dfix, lam, dmin, A, y, out):
            return False
        if not clamp_crossed(th, out, lo, hi, fixed, dfix):
            break
    return True


@njit(parallel=True, cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST)
def lm_kernel(x, theta0, lo, hi, parents, offsets, starts, stops, kind, axis, dof_joint, ee, ee_ptr,
              ee_dofs, kmax, max_iter, gtol, ftol, lam0, dmin, eps_active,
              theta_out, f_out, it_out, conv_out, want_pos, pos_out):
    """Bound-constrained Levenberg–Marquardt, one particle per prange iteration.

    See :func:`artrack.manifold.projection._lm_reference` for the algorithm. With ``want_pos`` the
    positions (J, 3) of every point at the solution go to ``pos_out[k]``: the forward kinematics of
    the last accepted iterate, which the solve computed already (a final rejected trial overwrote
    the scratch buffer, and only then is the FK redone).
    """
    N = theta0.shape[0]
    D = theta0.shape[1]
    J = parents.shape[0]
    for k in prange(N):
        pos, R, waxis = _fk_scratch(J, D)
        cb = np.empty((kmax, 3))
        H = np.empty((D, D))
        H2 = np.empty((D, D))
        A = np.empty((D, D))
        g = np.empty(D)
        g2 = np.empty(D)
        y = np.empty(D)
        step = np.empty(D)
        th = np.empty(D)
        th2 = np.empty(D)
        active = np.zeros(D, dtype=np.bool_)
        fixed = np.zeros(D, dtype=np.bool_)
        dfix = np.empty(D)
        xk = x[k]
        _start(theta0[k], lo, hi, th)
        f = _evaluate(th, xk, parents, offsets, starts, stops, kind, axis, dof_joint, ee, ee_ptr,
                      ee_dofs, 2, pos, R, waxis, cb, H, g)
        lam = lam0
        it = 0
        conv = False
        while it < max_iter:
            w = _projected_gradient_norm(th, g, lo, hi)
            if w <= gtol:
                conv = True
                break
            eps = eps_active if eps_active < w else w
            for n in range(D):
                active[n] = (th[n] <= lo[n] + eps and g[n] < 0.0) or (th[n] >= hi[n] - eps and g[n] > 0.0)
            it += 1
            ok = _bounded_step(th, H, g, active, lo, hi, lam, dmin, fixed, dfix, A, y, step)
            f2 = np.inf
            if ok:
                for n in range(D):
                    v = th[n] + step[n]
                    th2[n] = _clip(v, lo[n], hi[n])
                f2 = _evaluate(th2, xk, parents, offsets, starts, stops, kind, axis, dof_joint, ee,
                               ee_ptr, ee_dofs, 2, pos, R, waxis, cb, H2, g2)
            if f2 < f:
                # gain ratio: actual decrease over the decrease the linear model predicts,
                # pred = 2 gᵀd − dᵀHd for the step d actually taken (after clipping)
                pred = 0.0
                for n in range(D):
                    dn = th2[n] - th[n]
                    q = H[n, n] * dn
                    for m in range(n):
                        q += 2.0 * H[n, m] * (th2[m] - th[m])
                    pred += 2.0 * g[n] * dn - q * dn
                rho = (f - f2) / pred if pred > 0.0 else 0.0
                small = f - f2 <= ftol * f
                f = f2
                for n in range(D):
                    th[n] = th2[n]
                    g[n] = g2[n]
                    for m in range(n + 1):
                        H[n, m] = H2[n, m]
                c = 2.0 * rho - 1.0
                fac = 1.0 - c * c * c
                lam *= fac if fac > 1.0 / 3.0 else 1.0 / 3.0
                if lam < 1e-9:
                    lam = 1e-9
                if small:
                    conv = True
                    break
            else:
                lam *= 10.0
                if lam > 1e10:
                    conv = True  # no descent left at any step length: a stationary point to rounding
                    break
        _store(k, th, f, it, conv, theta_out, f_out, it_out, conv_out)
        if want_pos:
            # exact (no fast-math) forward kinematics at the solution, so that the filter's weights
            # equal those of forward_kinematics bit for bit (the fast-math FK of the solve differs in
            # the last bits); it costs one FK a particle, in cache, instead of a separate pass
            _fk_exact(th, parents, offsets, starts, stops, kind, axis, pos, R, waxis)
            for j in range(J):
                for c in range(3):
                    pos_out[k, j, c] = pos[j, c]


@njit(parallel=True, cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST)
def steepest_kernel(x, theta0, lo, hi, parents, offsets, starts, stops, kind, axis, dof_joint, ee,
                    ee_ptr, ee_dofs, kmax, max_iter, gtol, ftol, alpha0, sigma, max_backtrack,
                    theta_out, f_out, it_out, conv_out):
    """Projected steepest descent with an Armijo search along the projection arc (the paper's method).

    See :func:`artrack.manifold.projection._steepest_reference` for the algorithm.
    """
    N = theta0.shape[0]
    D = theta0.shape[1]
    J = parents.shape[0]
    for k in prange(N):
        pos, R, waxis = _fk_scratch(J, D)
        cb = np.empty((kmax, 3))
        H = np.empty((1, 1))
        g = np.empty(D)
        g2 = np.empty(D)
        th = np.empty(D)
        th2 = np.empty(D)
        xk = x[k]
        _start(theta0[k], lo, hi, th)
        f = _evaluate(th, xk, parents, offsets, starts, stops, kind, axis, dof_joint, ee, ee_ptr,
                      ee_dofs, 1, pos, R, waxis, cb, H, g)
        alpha = alpha0
        it = 0
        conv = False
        while it < max_iter:
            if _projected_gradient_norm(th, g, lo, hi) <= gtol:
                conv = True
                break
            it += 1
            a = 2.0 * alpha
            accepted = False
            f2 = f
            for _ in range(max_backtrack):
                dec = 0.0
                for n in range(D):
                    v = th[n] + a * g[n]
                    v = _clip(v, lo[n], hi[n])
                    th2[n] = v
                    dec += g[n] * (v - th[n])
                f2 = _evaluate(th2, xk, parents, offsets, starts, stops, kind, axis, dof_joint, ee,
                               ee_ptr, ee_dofs, 1, pos, R, waxis, cb, H, g2)
                if f2 <= f - 2.0 * sigma * dec:
                    accepted = True
                    break
                a *= 0.5
            if not accepted:
                conv = True  # the line search found no decrease: stationary to rounding
                break
            small = f - f2 <= ftol * f
            f = f2
            alpha = a
            for n in range(D):
                th[n] = th2[n]
                g[n] = g2[n]
            if small:
                conv = True
                break
        _store(k, th, f, it, conv, theta_out, f_out, it_out, conv_out)


@njit(cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST)
def ee_jacobian_one(th, parents, offsets, starts, stops, kind, axis, dof_joint, ee, ee_ptr, ee_dofs,
                    F, Jd):
    """Serial F(θ) (3L,) and dense end-effector Jacobian (3L, D) of one pose, for callers that
    solve one particle at a time (the scipy baseline of the benchmark)."""
    J = parents.shape[0]
    D = th.shape[0]
    pos, R, waxis = _fk_scratch(J, D)
    fk_one(th, parents, offsets, starts, stops, kind, axis, pos, R, waxis)
    Jd[:, :] = 0.0
    for l in range(ee.shape[0]):
        i = ee[l]
        for c in range(3):
            F[3 * l + c] = pos[i, c]
        for q in range(ee_ptr[l], ee_ptr[l + 1]):
            n = ee_dofs[q]
            Jd[3 * l, n], Jd[3 * l + 1, n], Jd[3 * l + 2, n] = jacobian_column(n, i, kind, dof_joint,
                                                                              waxis, pos)
