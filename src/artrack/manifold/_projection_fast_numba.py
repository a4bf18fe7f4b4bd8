"""Compiled fast projection (``method="lm-fast"``): Numba, parallel over particles.

Same algorithm, step for step, as the NumPy reference
:func:`artrack.manifold.projection_fast._lm_fast_reference` (tests compare them). What makes it
cheaper than the exact ``"lm"`` kernel (:mod:`artrack.manifold._projection_numba`), for the same
problem and stopping tolerances:

* the DoFs are eliminated in the tree's post-order (a joint's DoFs after all its descendants'),
  so the Cholesky factor of JᵀJ has no fill outside the envelope of JᵀJ, and the envelope
  (profile) factorisation skips the zeros between the limbs: ~800 multiply-adds instead of D³/6;
* one JᵀJ and one factorisation a particle in the usual case: after an accepted step the next
  step is a chord (simplified Gauss–Newton) step with the same factor, which costs a Jᵀr and a
  back-substitution; the solve stops when the step's predicted decrease is below ``ftol``·f;
* Jᵀr, which every step needs, is one backward pass over the tree (:func:`_gradient_tree`, O(J + D))
  rather than a sum over the Jacobian's columns; the columns are formed only where JᵀJ is;
* the factor keeps the reciprocal of its diagonal, so that no division lies on the solves' and the
  factorisation's dependency chains;
* the forward kinematics is exact (not fast-math) throughout, so the positions at the solution
  are those of :func:`artrack.forward_kinematics`, bit for bit, and are handed out as they are;
* the targets x = F(θ0) + σ ⊙ z can be formed inside (``offsets``), from the forward kinematics
  at θ0 the solve needs anyway, instead of in a separate pass;
* scratch arrays are allocated once per chunk of particles, not once per particle.

DoF-indexed arrays of the solve (g, H, the factor, the step, θ in ``pth``) are kept in the
permuted (post-order) numbering ``p``; ``perm[p]`` is the DoF's index in θ.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..core._kinematics_numba import jacobian_column
from ._projection_numba import _FAST, _clip, _fk_exact, add_jtj_lower, clamp_crossed

#: an accepted chord step whose gain ratio (actual / predicted decrease) is below this renews the factor
CHORD_RHO = 0.25



@njit(cache=True, boundscheck=False, fastmath=False)
def _offset_targets(pos, ee, std, z, xk):
    """xk = F + std ⊙ z without contraction (rounded as NumPy's ``F + std * z``)."""
    for l in range(ee.shape[0]):
        for c in range(3):
            t = std[3 * l + c] * z[3 * l + c]
            xk[3 * l + c] = pos[ee[l], c] + t


@njit(cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST, inline="always")
def _objective(xk, pos, ee):
    """f = ‖x − F(θ)‖² from the positions ``pos`` (J, 3)."""
    f = 0.0
    for l in range(ee.shape[0]):
        i = ee[l]
        r0 = xk[3 * l] - pos[i, 0]
        r1 = xk[3 * l + 1] - pos[i, 1]
        r2 = xk[3 * l + 2] - pos[i, 2]
        f += r0 * r0 + r1 * r1 + r2 * r2
    return f


@njit(cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST)
def _jtj(pos, waxis, kind, dof_joint, ee, ee_ptr, ee_nd, ee_pd, first, cb, H):
    """The lower envelope of H = JᵀJ (permuted) at the kinematics ``pos``, ``waxis``; ``cb`` (kmax, 3)
    holds one end-effector's Jacobian columns at a time."""
    D = H.shape[0]
    for p in range(D):
        for q in range(first[p], p + 1):
            H[p, q] = 0.0
    for l in range(ee.shape[0]):
        i = ee[l]
        q0 = ee_ptr[l]
        q1 = ee_ptr[l + 1]
        for q in range(q0, q1):
            c0, c1, c2 = jacobian_column(ee_nd[q], i, kind, dof_joint, waxis, pos)
            cb[q - q0, 0] = c0
            cb[q - q0, 1] = c1
            cb[q - q0, 2] = c2
        # ee_pd ascending within an end-effector: (pa, pb) with b <= a is in the lower triangle
        add_jtj_lower(H, cb, ee_pd, q0, q1)


@njit(cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST)
def _gradient_tree(xk, pos, waxis, parents, kind, dof_joint, ee, perm, S, M, g):
    """g = Jᵀ(x − F) (permuted) by one backward pass over the tree, without the Jacobian's columns.

    With r_l = x_l − F_l, q = p − p_root, S_j = Σ r_l and M_j = Σ q_l × r_l over the end-effectors l
    in the subtree of point j (j included), a translation DoF of j has g = a · S_j and a rotation DoF
    of j (world axis a) g = Σ_l a · ((q_l − q_j) × r_l) = a · (M_j − q_j × S_j): O(J + D) work instead
    of one column per (end-effector, DoF) pair. Positions are taken from the root so that the
    cancellation in M_j − q_j × S_j is bounded by the body's size, not by where it stands in the
    room; the point j's own term, (q_j − q_j) × r_j = 0, cancels to rounding. ``S`` and ``M`` are
    (J, 3) scratch."""
    J = parents.shape[0]
    for j in range(J):
        for c in range(3):
            S[j, c] = 0.0
            M[j, c] = 0.0
    for l in range(ee.shape[0]):
        i = ee[l]
        r0 = xk[3 * l] - pos[i, 0]
        r1 = xk[3 * l + 1] - pos[i, 1]
        r2 = xk[3 * l + 2] - pos[i, 2]
        q0 = pos[i, 0] - pos[0, 0]
        q1 = pos[i, 1] - pos[0, 1]
        q2 = pos[i, 2] - pos[0, 2]
        S[i, 0] += r0
        S[i, 1] += r1
        S[i, 2] += r2
        M[i, 0] += q1 * r2 - q2 * r1
        M[i, 1] += q2 * r0 - q0 * r2
        M[i, 2] += q0 * r1 - q1 * r0
    for j in range(J - 1, 0, -1):  # a point's parent precedes it
        par = parents[j]
        if par >= 0:
            for c in range(3):
                S[par, c] += S[j, c]
                M[par, c] += M[j, c]
    for p in range(perm.shape[0]):
        n = perm[p]
        j = dof_joint[n]
        s0 = S[j, 0]
        s1 = S[j, 1]
        s2 = S[j, 2]
        if kind[n] == 1:
            g[p] = waxis[n, 0] * s0 + waxis[n, 1] * s1 + waxis[n, 2] * s2
        else:
            q0 = pos[j, 0] - pos[0, 0]
            q1 = pos[j, 1] - pos[0, 1]
            q2 = pos[j, 2] - pos[0, 2]
            m0 = M[j, 0] - (q1 * s2 - q2 * s1)
            m1 = M[j, 1] - (q2 * s0 - q0 * s2)
            m2 = M[j, 2] - (q0 * s1 - q1 * s0)
            g[p] = waxis[n, 0] * m0 + waxis[n, 1] * m1 + waxis[n, 2] * m2


@njit(cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST, inline="always")
def _env_cholesky(A, first) -> bool:
    """A = L Lᵀ in place on the envelope rows (row p holds columns first[p]..p); False if not definite.

    The diagonal is stored as its reciprocal, 1 / L[p, p]: the factorisation's and the solves' divisions,
    which lie on the dependency chain of every row, become multiplications."""
    D = A.shape[0]
    for i in range(D):
        fi = first[i]
        for j in range(fi, i):
            s = A[i, j]
            k0 = first[j] if first[j] > fi else fi
            for k in range(k0, j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s * A[j, j]
        s = A[i, i]
        for k in range(fi, i):
            s -= A[i, k] * A[i, k]
        if not s > 0.0:
            return False
        A[i, i] = 1.0 / np.sqrt(s)
    return True


@njit(cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST, inline="always")
def _env_solve(L, first, b):
    """Solve L Lᵀ x = b in place on ``b`` with the envelope factor of :func:`_env_cholesky`
    (reciprocal diagonal)."""
    D = L.shape[0]
    for i in range(D):
        s = b[i]
        for k in range(first[i], i):
            s -= L[i, k] * b[k]
        b[i] = s * L[i, i]
    for i in range(D - 1, -1, -1):
        v = b[i] * L[i, i]
        b[i] = v
        for k in range(first[i], i):
            b[k] -= L[i, k] * v


@njit(cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST, inline="always")
def _h_entry(H, first, i, j):
    """H[i, j] of the symmetric matrix stored as its lower envelope."""
    if j > i:
        i, j = j, i
    return H[i, j] if j >= first[i] else 0.0


@njit(cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST)
def _fast_bounded_step(pth, H, g, active, plo, phi, lam, dmin, first, fixed, dfix, A, out):
    """The bounded damped step of the exact solver (same rules), on the envelope: ε-active DoFs stay,
    free DoFs whose step leaves the box are clamped to the bound they cross and the rest re-solved.
    Leaves the factor in A and the final fixed set in ``fixed``; False when not definite."""
    D = pth.shape[0]
    for p in range(D):
        fixed[p] = active[p]
        dfix[p] = 0.0
    clamped = False
    for _ in range(D + 1):
        for i in range(D):
            for j in range(first[i], i):
                A[i, j] = H[i, j]
            A[i, i] = H[i, i] + lam * (H[i, i] + dmin)
        for i in range(D):
            if fixed[i]:
                # a fixed DoF: an identity row and column (the envelope's part of them)
                for j in range(first[i], i):
                    A[i, j] = 0.0
                A[i, i] = 1.0
                for r in range(i + 1, D):
                    if first[r] <= i:
                        A[r, i] = 0.0
        if not _env_cholesky(A, first):
            return False
        for i in range(D):
            out[i] = dfix[i] if fixed[i] else g[i]
        if clamped:
            # the free rows carry the coupling of the clamped DoFs' prescribed displacements
            for i in range(D):
                if not fixed[i]:
                    s = out[i]
                    for j in range(D):
                        if fixed[j] and dfix[j] != 0.0:
                            s -= _h_entry(H, first, i, j) * dfix[j]
                    out[i] = s
        _env_solve(A, first, out)
        if not clamp_crossed(pth, out, plo, phi, fixed, dfix):
            break
        clamped = True
    return True


@njit(cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST, inline="always")
def _chord_step(pth, g, plo, phi, fixed, A, first, out) -> bool:
    """The step with the factor in A and its fixed set: fixed DoFs stay, the free ones solve
    A δ = g. False when a free DoF would leave the box (the step then needs a fresh factor)."""
    D = pth.shape[0]
    for p in range(D):
        out[p] = 0.0 if fixed[p] else g[p]
    _env_solve(A, first, out)
    for p in range(D):
        if not fixed[p]:
            v = pth[p] + out[p]
            if v < plo[p] or v > phi[p]:
                return False
    return True


@njit(cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST, inline="always")
def _predicted(pth, pth2, step, g, H, plo, phi, first):
    """pth2 <- clip(pth + step), and the decrease the linear model predicts for the step d actually
    taken, 2 gᵀd − dᵀHd (H from its lower envelope)."""
    D = pth.shape[0]
    for p in range(D):
        pth2[p] = _clip(pth[p] + step[p], plo[p], phi[p])
    pred = 0.0
    for p in range(D):
        dp = pth2[p] - pth[p]
        q = H[p, p] * dp
        for m in range(first[p], p):
            q += 2.0 * H[p, m] * (pth2[m] - pth[m])
        pred += 2.0 * g[p] * dp - q * dp
    return pred


@njit(cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST)
def _parent(th, parents, offsets, starts, stops, kind, axis, dof_joint, ee, ee_ptr, ee_nd, ee_pd, first,
            lam0, dmin, pos, R, waxis, cb, Hp, Ap) -> bool:
    """What every particle started at θ0 = ``th`` shares: the exact forward kinematics (pos, R, waxis),
    H = JᵀJ (lower envelope) and the factor of H + λ0 diag(diag H + dmin) with no DoF fixed in ``Ap``.
    False when it is not definite (every particle then makes its own bounded step)."""
    D = th.shape[0]
    _fk_exact(th, parents, offsets, starts, stops, kind, axis, pos, R, waxis)
    _jtj(pos, waxis, kind, dof_joint, ee, ee_ptr, ee_nd, ee_pd, first, cb, Hp)
    for p in range(D):
        for q in range(first[p], p):
            Ap[p, q] = Hp[p, q]
        Ap[p, p] = Hp[p, p] + lam0 * (Hp[p, p] + dmin)
    return _env_cholesky(Ap, first)


@njit(cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST)
def _solve_one(xk, th, pth, pth2, th2, plo, phi, perm, parents, offsets, starts, stops, kind, axis,
               dof_joint, ee, ee_ptr, ee_nd, ee_pd, first, max_iter, gtol, ftol, lam0, dmin, eps_active,
               chord_ratio, bufs, cb, Hp, Ap, parent_ok, Hown, Aown, g, step, active, fixed, dfix, S, M):
    """One particle's solve from its parent's θ0 = ``th`` (in the box), whose kinematics is ``bufs[2]``
    and whose JᵀJ and undamped-set factor are ``Hp``, ``Ap``.

    Returns (f, iterations, converged, index of the buffer holding the solution's kinematics).
    """
    D = th.shape[0]
    cur = 2
    pos = bufs[2][0]
    f = _objective(xk, pos, ee)
    _gradient_tree(xk, pos, bufs[2][2], parents, kind, dof_joint, ee, perm, S, M, g)  # g = Jᵀr at θ0
    H = Hp  # JᵀJ of the model: the parent's until a fresh one is formed at a later iterate
    A = Ap  # the factor of the last fresh step: the parent's (no DoF fixed) until one is made here
    h_here = True  # H was computed at the current iterate
    factor = parent_ok  # A holds a usable factor
    factor_here = parent_ok  # ... made at the current iterate with the current λ
    for p in range(D):
        fixed[p] = False
        pth[p] = th[perm[p]]
    lam = lam0
    it = 0
    conv = False
    pred_last = np.inf
    while it < max_iter:
        w = 0.0
        for p in range(D):
            v = _clip(pth[p] + 2.0 * g[p], plo[p], phi[p])
            d = abs(v - pth[p])
            if d > w:
                w = d
        if w <= gtol:
            conv = True
            break
        eps = eps_active if eps_active < w else w
        same = True
        for p in range(D):
            a = (pth[p] <= plo[p] + eps and g[p] < 0.0) or (pth[p] >= phi[p] - eps and g[p] > 0.0)
            active[p] = a
            if a != fixed[p]:
                same = False
        chord = False
        ok = False
        pred = 0.0
        if factor and same:
            # the factor fits this active set: a step with it is the fresh step when it was made here
            # (the parent's at θ0), else a chord step
            if _chord_step(pth, g, plo, phi, fixed, A, first, step):
                pred = _predicted(pth, pth2, step, g, H, plo, phi, first)
                if factor_here:
                    ok = True
                else:
                    # a chord step that contracts slowly is not worth its cheapness: a fresh factor instead
                    chord = pred <= ftol * f or pred <= chord_ratio * pred_last
                    ok = chord
        if not ok:
            if not h_here:
                pos, R, waxis = bufs[cur]
                H = Hown  # g is the current iterate's already
                _jtj(pos, waxis, kind, dof_joint, ee, ee_ptr, ee_nd, ee_pd, first, cb, H)
                h_here = True
            A = Aown
            ok = _fast_bounded_step(pth, H, g, active, plo, phi, lam, dmin, first, fixed, dfix, A, step)
            factor = ok
            factor_here = ok
            if ok:
                pred = _predicted(pth, pth2, step, g, H, plo, phi, first)
        it += 1
        f2 = np.inf
        nxt = 1 if cur == 0 else 0
        if ok:
            if pred <= ftol * f:
                conv = True  # no step can gain more than ftol·f by the model: optimal to that tolerance
                break
            for p in range(D):
                th2[perm[p]] = pth2[p]
            pos, R, waxis = bufs[nxt]
            _fk_exact(th2, parents, offsets, starts, stops, kind, axis, pos, R, waxis)
            f2 = _objective(xk, pos, ee)
        if f2 < f:
            rho = (f - f2) / pred if pred > 0.0 else 0.0
            small = f - f2 <= ftol * f
            pred_last = pred
            f = f2
            cur = nxt
            for p in range(D):
                pth[p] = pth2[p]
            for n in range(D):
                th[n] = th2[n]
            h_here = False
            factor_here = False
            if chord:
                # a chord step is judged by its own model: a poor one (small gain ratio) says the
                # factor is stale, not that θ is optimal, so it neither stops the solve nor moves λ
                if rho < CHORD_RHO:
                    factor = False
                    small = False
            else:
                c = 2.0 * rho - 1.0
                fac = 1.0 - c * c * c
                lam *= fac if fac > 1.0 / 3.0 else 1.0 / 3.0
                if lam < 1e-9:
                    lam = 1e-9
            if small:
                conv = True
                break
            pos, R, waxis = bufs[cur]
            _gradient_tree(xk, pos, waxis, parents, kind, dof_joint, ee, perm, S, M, g)
        elif chord:
            factor = False  # the stale model failed: a fresh factor at this iterate, same damping
        else:
            factor = False
            factor_here = False
            lam *= 10.0
            if lam > 1e10:
                conv = True  # no descent left at any step length: a stationary point to rounding
                break
    return f, it, conv, cur


@njit(cache=True, boundscheck=False, inline="always")
def _same_row(a, k):
    """a[k] == a[k - 1] exactly (a copy made by resampling)."""
    for n in range(a.shape[1]):
        if a[k, n] != a[k - 1, n]:
            return False
    return True


@njit(parallel=True, cache=True, boundscheck=False, error_model="numpy", fastmath=_FAST)
def lm_fast_kernel(x, theta0, offsets_mode, std, z, lo, hi, perm, plo, phi, parents, offsets, starts,
                   stops, kind, axis, dof_joint, ee, ee_ptr, ee_nd, ee_pd, first, kmax, max_iter, gtol,
                   ftol, lam0, dmin, eps_active, chord_ratio, n_chunks, theta_out, f_out, it_out, conv_out,
                   want_pos, pos_out):
    """Fast bounded Levenberg–Marquardt, a chunk of particles per prange iteration.

    With ``offsets_mode`` the targets are x[k] = F(θ0[k]) + std ⊙ z[k], written into ``x``;
    otherwise ``x`` is read. θ0 must be inside the box [lo, hi]. A run of equal rows of θ0 (the
    copies of one particle that resampling puts side by side) shares one :func:`_parent`. With
    ``want_pos`` the positions (J, 3) of every point at the solution go to ``pos_out[k]``.
    """
    N = theta0.shape[0]
    D = theta0.shape[1]
    J = parents.shape[0]
    for c in prange(n_chunks):
        k0 = (N * c) // n_chunks
        k1 = (N * (c + 1)) // n_chunks
        bufs = ((np.empty((J, 3)), np.empty((J, 3, 3)), np.empty((D, 3))),
                (np.empty((J, 3)), np.empty((J, 3, 3)), np.empty((D, 3))),
                (np.empty((J, 3)), np.empty((J, 3, 3)), np.empty((D, 3))))
        cb = np.empty((kmax, 3))
        Hp = np.zeros((D, D))
        Ap = np.zeros((D, D))
        Hown = np.zeros((D, D))
        Aown = np.zeros((D, D))
        g = np.empty(D)
        step = np.empty(D)
        th = np.empty(D)
        th2 = np.empty(D)
        pth = np.empty(D)
        pth2 = np.empty(D)
        active = np.zeros(D, dtype=np.bool_)
        fixed = np.zeros(D, dtype=np.bool_)
        dfix = np.empty(D)
        S = np.empty((J, 3))
        M = np.empty((J, 3))
        parent_ok = False
        for k in range(k0, k1):
            pos, R, waxis = bufs[2]
            if k == k0 or not _same_row(theta0, k):
                parent_ok = _parent(theta0[k], parents, offsets, starts, stops, kind, axis, dof_joint, ee,
                                    ee_ptr, ee_nd, ee_pd, first, lam0, dmin, pos, R, waxis, cb, Hp, Ap)
            for n in range(D):
                th[n] = theta0[k, n]
            xk = x[k]
            if offsets_mode:
                _offset_targets(pos, ee, std, z[k], xk)
            f, it, conv, cur = _solve_one(xk, th, pth, pth2, th2, plo, phi, perm, parents, offsets, starts,
                                          stops, kind, axis, dof_joint, ee, ee_ptr, ee_nd, ee_pd, first,
                                          max_iter, gtol, ftol, lam0, dmin, eps_active, chord_ratio, bufs,
                                          cb, Hp, Ap, parent_ok, Hown, Aown, g, step, active, fixed,
                                          dfix, S, M)
            for n in range(D):
                theta_out[k, n] = th[n]
            f_out[k] = f
            it_out[k] = it
            conv_out[k] = conv
            if want_pos:
                pos = bufs[cur][0]
                for j in range(J):
                    for c3 in range(3):
                        pos_out[k, j, c3] = pos[j, c3]
