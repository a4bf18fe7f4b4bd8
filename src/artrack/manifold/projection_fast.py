"""The fast projection solver, ``method="lm-fast"``: the bounded LM of ``"lm"`` with one factorisation.

Same problem as :func:`artrack.manifold.projection.project` (paper Eq. 6),
θ = argmin ‖x − F(θ)‖² subject to l ≤ θ ≤ u, started at θ0, with the same
ε-active set, bounded damped Gauss–Newton step, Nielsen damping update and
tolerances. It differs from the exact ``"lm"`` solver in what it recomputes:

* after an accepted step it does not form JᵀJ at the new iterate; the next step
  is a *chord* (simplified Gauss–Newton) step, δ = A⁻¹ g with the factor A of
  the last fresh step and its fixed set, so it costs one Jᵀr and a
  back-substitution. A fresh JᵀJ and factorisation are made when the active
  set changes, when the chord step would leave the box, when its predicted
  decrease is above ``chord_ratio`` (0.1) times the last accepted step's (a
  slow contraction), or when it fails to lower f. An accepted chord step with
  a gain ratio below 0.25 renews the factor too; it does not move λ (the
  damping follows the fresh steps) and does not stop the solve on ``ftol``;
* before trying a step it compares the decrease the linear model predicts,
  pred = 2gᵀd − dᵀHd (d the clipped step), with ``ftol``·f: when even the
  model's best step gains less, the iterate is optimal to that tolerance and
  the solve stops without evaluating the trial. With ``"lm"`` the same
  tolerance is applied to the actual decrease, one forward kinematics later;
* the stops on the projected gradient (``gtol``), on an accepted step's
  actual decrease (``ftol``) and on the damping (λ > 1e10) are unchanged.

Copies of one particle, which resampling puts side by side in θ0, share the
work that depends on θ0 alone: the forward kinematics, JᵀJ and the factor of
the first step (λ0, no DoF fixed). A particle then pays for its own Jᵀr (one
backward pass over the tree), back-substitutions and trial kinematics: at the
prior's ftol = 1e-2 on the bench clip about 2.5 linear solves (the first with
the shared factor, then chord steps, the last one the stop test), 1.8 forward
kinematics and, for one particle in six, one more JᵀJ and factorisation.
``iterations`` counts the linear solves. The objective agrees
with ``"lm"`` and with scipy's bounded least squares to the tolerance (tests);
the iterates are not bit-identical to ``"lm"``'s, which the paper protocol
keeps for reproducibility.

The compiled kernel (:mod:`artrack.manifold._projection_fast_numba`) also
eliminates the DoFs in the tree's post-order, where the factor of JᵀJ keeps
the envelope of JᵀJ (:func:`fast_structure`), and uses exact forward
kinematics, so the positions it returns are :func:`artrack.forward_kinematics`'s.
:func:`_lm_fast_reference` is its plain NumPy reference, one particle at a time
with dense matrices in the skeleton's DoF order.
"""

from __future__ import annotations

import numpy as np

from ..core.kinematics import end_effector_jacobian, end_effector_positions
from ..core.skeleton import Skeleton
from ._projection_fast_numba import CHORD_RHO

__all__ = ["fast_structure", "solve_fast", "_lm_fast_reference"]


def fast_structure(skeleton: Skeleton):
    """The permuted structure of the fast kernel (cached on the skeleton).

    Returns ``perm`` (D,) the DoF index of each permuted position (the joints in post-order, children
    before parents, each joint's DoFs in their order); ``ee_nd``/``ee_pd`` the DoFs that move each
    end-effector (CSR with the projection's ``ee_ptr``), natural and permuted, ascending in the
    permuted order; ``first`` (D,) the first column of each row of the lower envelope of JᵀJ.
    """
    cache = skeleton._cache
    if "projection_fast_structure" not in cache:
        from .structure import _structure

        parents, _, starts, stops, *_rest = _structure(skeleton)
        ee_ptr, ee_dofs = _rest[-3], _rest[-2]
        J = len(parents)
        children = [[] for _ in range(J)]
        roots = []
        for j, p in enumerate(parents):
            (roots if p < 0 else children[p]).append(j)
        order = []
        stack = [(r, False) for r in reversed(roots)]
        while stack:  # iterative post-order: a joint after all of its descendants
            j, seen = stack.pop()
            if seen:
                order.append(j)
                continue
            stack.append((j, True))
            stack.extend((c, False) for c in reversed(children[j]))
        perm = np.array([n for j in order for n in range(starts[j], stops[j])], dtype=np.int64)
        iperm = np.empty_like(perm)
        iperm[perm] = np.arange(len(perm))
        D = len(perm)
        ee_pd = np.empty_like(ee_dofs)
        first = np.arange(D, dtype=np.int64)
        for l in range(len(ee_ptr) - 1):
            q0, q1 = ee_ptr[l], ee_ptr[l + 1]
            pd = np.sort(iperm[ee_dofs[q0:q1]])
            ee_pd[q0:q1] = pd
            if len(pd):
                first[pd] = np.minimum(first[pd], pd[0])
        ee_nd = perm[ee_pd] if len(ee_pd) else ee_pd.copy()
        cache["projection_fast_structure"] = (perm, np.ascontiguousarray(ee_nd), np.ascontiguousarray(ee_pd),
                                              first)
    return cache["projection_fast_structure"]


def solve_fast(skeleton: Skeleton, x, theta0, opts: dict, want_positions: bool, *, std=None, z=None):
    """Run the compiled fast kernel: ``(theta, f, iterations, converged, positions or None, x)``.

    ``theta0`` (N, D) inside the box, C-contiguous. Either ``x`` (N, 3L) is given, or ``std`` (3L,) and
    ``z`` (N, 3L) and the targets x = F(θ0) + std ⊙ z are formed inside the kernel (and returned).
    """
    import numba

    from . import _projection_fast_numba as kern
    from .structure import _structure

    parents, offsets, starts, stops, kind, axis, dof_joint, ee, ee_ptr, _, kmax = _structure(skeleton)
    perm, ee_nd, ee_pd, first = fast_structure(skeleton)
    N, D = theta0.shape
    lo = np.ascontiguousarray(skeleton.lower)
    hi = np.ascontiguousarray(skeleton.upper)
    offsets_mode = x is None
    if offsets_mode:
        x = np.empty((N, 3 * skeleton.n_end_effectors))
        std = np.ascontiguousarray(std, dtype=np.float64)
        z = np.ascontiguousarray(z, dtype=np.float64)
    else:
        std = np.zeros(1)
        z = np.zeros((1, 1))
    theta = np.empty((N, D))
    f = np.empty(N)
    it = np.empty(N, dtype=np.int64)
    conv = np.empty(N, dtype=np.bool_)
    pos = np.empty((N if want_positions else 1, skeleton.n_joints, 3))
    # several chunks a thread: the scratch is allocated once a chunk, and particles that need more
    # iterations than others do not leave a thread idle at the end
    n_chunks = max(1, min(N, 8 * numba.get_num_threads()))
    kern.lm_fast_kernel(x, theta0, offsets_mode, std, z, lo, hi, perm, np.ascontiguousarray(lo[perm]),
                        np.ascontiguousarray(hi[perm]), parents, offsets, starts, stops, kind, axis, dof_joint,
                        ee, ee_ptr, ee_nd, ee_pd, first, kmax, int(opts["max_iter"]), float(opts["gtol"]),
                        float(opts["ftol"]), float(opts["lam0"]), float(opts["dmin"]),
                        float(opts["eps_active"]), float(opts["chord_ratio"]), n_chunks, theta, f, it, conv, bool(want_positions), pos)
    return theta, f, it, conv, (pos if want_positions else None), x


# --------------------------------------------------------------------------- reference
def _eval_one(skeleton, xk, th, want_h=True):
    """f, g = Jᵀr (D,) and H = JᵀJ (D, D) (None without ``want_h``) at one pose, NumPy kinematics."""
    F, Jac = end_effector_jacobian(skeleton, th[None], backend="numpy")
    r = xk - F.reshape(-1)
    return float(r @ r), Jac[0].T @ r, (Jac[0].T @ Jac[0] if want_h else None)


def _bounded_step_one(th, H, g, active, lo, hi, lam, dmin):
    """One particle's bounded damped step: ``(step, A, fixed)``, A the last reduced matrix, or None
    when it is not positive definite (the kernel's Cholesky test)."""
    D = len(th)
    eye = np.eye(D, dtype=bool)
    A0 = H + np.diag(lam * (np.diag(H) + dmin))
    fixed = active.copy()
    dfix = np.zeros(D)
    for _ in range(D + 1):
        A = np.where(fixed[:, None] | fixed[None, :], eye, A0)
        try:
            np.linalg.cholesky(A)
        except np.linalg.LinAlgError:
            return None
        b = np.where(fixed, dfix, g - H @ np.where(fixed, dfix, 0.0))
        step = np.linalg.solve(A, b)
        v = th + step
        below = ~fixed & (v < lo)
        above = ~fixed & (v > hi)
        if not np.any(below | above):
            break
        dfix = np.where(below, lo - th, np.where(above, hi - th, dfix))
        fixed = fixed | below | above
    return step, A, fixed


def _predicted(th, step, g, H, lo, hi):
    """The step actually taken, θ2 = clip(θ + step), and the model's predicted decrease 2gᵀd − dᵀHd."""
    th2 = np.clip(th + step, lo, hi)
    d = th2 - th
    return th2, float(2.0 * g @ d - d @ H @ d)


def _lm_fast_one(skeleton, xk, th, max_iter, gtol, ftol, lam0, dmin, eps_active, chord_ratio):
    """One particle of :func:`_lm_fast_reference`: ``(theta, f, iterations, converged)``."""
    lo, hi = skeleton.lower, skeleton.upper
    f, g, H = _eval_one(skeleton, xk, th)
    h_here, factor = True, None
    lam, it, conv, pred_last = float(lam0), 0, False, np.inf
    while it < max_iter:
        w = np.max(np.abs(np.clip(th + 2.0 * g, lo, hi) - th), initial=0.0)
        if w <= gtol:
            conv = True
            break
        eps = min(eps_active, w)
        active = ((th <= lo + eps) & (g < 0)) | ((th >= hi - eps) & (g > 0))
        step, chord, pred = None, False, 0.0
        if factor is not None and not h_here and np.array_equal(active, factor[1]):
            A, fixed = factor
            s = np.linalg.solve(A, np.where(fixed, 0.0, g))
            v = th + s
            if not np.any(~fixed & ((v < lo) | (v > hi))):
                th2, pred = _predicted(th, s, g, H, lo, hi)
                chord = pred <= ftol * f or pred <= chord_ratio * pred_last
                step = s if chord else None
        if not chord:
            if not h_here:
                f, g, H = _eval_one(skeleton, xk, th)
                h_here = True
            res = _bounded_step_one(th, H, g, active, lo, hi, lam, dmin)
            factor = None if res is None else (res[1], res[2])
            step = None if res is None else res[0]
            if step is not None:
                th2, pred = _predicted(th, step, g, H, lo, hi)
        it += 1
        f2 = np.inf
        if step is not None:
            if pred <= ftol * f:
                conv = True
                break
            r2 = xk - end_effector_positions(skeleton, th2[None], backend="numpy").reshape(-1)
            f2 = float(r2 @ r2)
        if f2 < f:
            rho = (f - f2) / pred if pred > 0 else 0.0
            small = f - f2 <= ftol * f
            pred_last = pred
            f, th, h_here = f2, th2, False
            if not chord:
                lam = max(lam * max(1.0 - (2.0 * rho - 1.0) ** 3, 1.0 / 3.0), 1e-9)
            elif rho < CHORD_RHO:
                factor, small = None, False
            if small:
                conv = True
                break
            _, g, _ = _eval_one(skeleton, xk, th, want_h=False)
        elif chord:
            factor = None
        else:
            factor = None
            lam *= 10.0
            if lam > 1e10:
                conv = True
                break
    return th, f, it, conv


def _lm_fast_reference(skeleton, x, theta0, *, max_iter, gtol, ftol, lam0, dmin, eps_active, chord_ratio):
    """Plain NumPy ``"lm-fast"`` (see the module docstring), one particle at a time:
    ``(theta, f, iterations, converged)``."""
    N = len(theta0)
    theta = np.empty_like(theta0)
    f = np.empty(N)
    it = np.empty(N, dtype=np.int64)
    conv = np.empty(N, dtype=bool)
    for k in range(N):
        theta[k], f[k], it[k], conv[k] = _lm_fast_one(skeleton, x[k], theta0[k].copy(), max_iter, gtol, ftol,
                                                      lam0, dmin, eps_active, chord_ratio)
    return theta, f, it, conv

