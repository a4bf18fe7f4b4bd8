"""The fast projection solver ``"lm-fast"``: kernel vs NumPy reference, copies sharing their start,
exact positions and targets, optimality, scipy, and the projected prior's accuracy with it."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import least_squares

from artrack.core.humans import default_human, default_motion
from artrack.core.kinematics import end_effector_jacobian, end_effector_positions, forward_kinematics
from artrack.errors import ArgumentError
from artrack.priors import ProjectedPrior
from artrack.manifold.projection import project, project_offsets, projected_gradient
from artrack.manifold.projection_fast import fast_structure

SK = default_human()
MOTION = default_motion()


def _case(n, noise, seed, copies=1):
    rng = np.random.default_rng(seed)
    th0 = np.repeat(MOTION.theta[rng.integers(0, MOTION.n_frames, n)], copies, axis=0)
    F = end_effector_positions(SK, th0).reshape(len(th0), -1)
    return F + noise * rng.standard_normal(F.shape), th0


def test_structure_is_a_post_order_with_the_envelope_of_jtj():
    perm, ee_nd, ee_pd, first = fast_structure(SK)
    assert sorted(perm) == list(range(SK.n_dof))
    # a joint's DoFs come after those of every joint below it
    where = np.empty_like(perm)
    where[perm] = np.arange(len(perm))
    moves = SK.dof_moves
    for a in range(SK.n_dof):
        for b in range(SK.n_dof):
            if SK.dof_joint[b] != SK.dof_joint[a] and moves[a, SK.dof_joint[b]]:
                assert where[a] > where[b]  # a moves b's joint: a is above b
    # every non-zero of JᵀJ (permuted) lies in the lower envelope
    _, J = end_effector_jacobian(SK, MOTION.theta[:3])
    H = np.einsum("nid,nie->de", np.abs(J), np.abs(J))[np.ix_(perm, perm)]
    for i in range(SK.n_dof):
        assert np.all(H[i, :first[i]] == 0.0)
    assert np.array_equal(perm[ee_pd], ee_nd)


@pytest.mark.parametrize("shift", [0.0, 50.0])
def test_tree_gradient_is_jacobian_transpose_residual(shift):
    """The kernel's backward-pass Jᵀr equals the dense Jacobian's, also for a body 50 m from the origin
    (positions are taken from the root, so the cancellation does not grow with the distance)."""
    from artrack.manifold import _projection_fast_numba as kern
    from artrack.manifold.projection import _structure

    parents, offsets, starts, stops, kind, axis, dof_joint, ee, *_ = _structure(SK)
    perm, *_ = fast_structure(SK)
    rng = np.random.default_rng(3)
    th = np.clip(MOTION.theta[rng.integers(0, MOTION.n_frames, 8)] + 0.3 * rng.standard_normal((8, SK.n_dof)),
                 SK.lower, SK.upper)
    th[:, SK.dof_kind == 1] += shift  # the root's translation DoFs move the whole body
    sk = SK if shift == 0.0 else SK.with_limits(np.minimum(SK.lower, th.min(0)), np.maximum(SK.upper, th.max(0)))
    F, Jac = end_effector_jacobian(sk, th, backend="numpy")
    J, D = SK.n_joints, SK.n_dof
    pos, R, waxis = np.empty((J, 3)), np.empty((J, 3, 3)), np.empty((D, 3))
    S, M, g = np.empty((J, 3)), np.empty((J, 3)), np.empty(D)
    for k in range(len(th)):
        x = F[k].reshape(-1) + 0.05 * rng.standard_normal(F[k].size)
        kern._fk_exact(th[k], parents, offsets, starts, stops, kind, axis, pos, R, waxis)
        kern._gradient_tree(x, pos, waxis, parents, kind, dof_joint, ee, perm, S, M, g)
        want = (Jac[k].T @ (x - F[k].reshape(-1)))[perm]
        np.testing.assert_allclose(g, want, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("noise", [0.003, 0.03])
def test_kernel_equals_reference(noise):
    x, th0 = _case(30, noise, 0)
    a = project(SK, x, th0, "lm-fast", backend="numba")
    b = project(SK, x, th0, "lm-fast", backend="numpy")
    np.testing.assert_allclose(a.objective, b.objective, rtol=1e-7, atol=1e-14)
    # positions to a micrometre (a flat valley leaves the last digits of a tight solve to rounding)
    np.testing.assert_allclose(end_effector_positions(SK, a.theta), end_effector_positions(SK, b.theta), atol=1e-6)
    # ... and so may the step the tight solve stops at: Numba compiles for the host CPU (its FMA and vector
    # width change the last bits); on an AMD EPYC 26 of 30 stopped at the same step, 30 of 30 elsewhere
    assert np.mean(a.iterations == b.iterations) >= 0.8
    # at the prior's loose tolerances a stopping test decided by rounding (an ill-conditioned step
    # differs in the 11th digit between the envelope Cholesky and LAPACK) may stop one step apart
    a = project(SK, x, th0, "lm-fast", backend="numba", gtol=1e-4, ftol=1e-3)
    b = project(SK, x, th0, "lm-fast", backend="numpy", gtol=1e-4, ftol=1e-3)
    close = np.isclose(a.objective, b.objective, rtol=1e-7, atol=1e-14)
    assert close.mean() >= 0.8 and np.allclose(a.objective, b.objective, rtol=1e-2)  # (the same 4 of 30 there)
    assert np.mean(a.iterations == b.iterations) >= 0.8


def test_copies_share_their_start_and_get_the_same_result_as_alone():
    # resampling puts the copies of a particle side by side; the kernel computes their common start once
    x, th0 = _case(6, 0.02, 1, copies=5)
    together = project(SK, x, th0, "lm-fast", want_positions=True, gtol=1e-4, ftol=1e-3)
    for k in range(len(x)):
        alone = project(SK, x[k:k + 1], th0[k:k + 1], "lm-fast", want_positions=True, gtol=1e-4, ftol=1e-3)
        assert np.array_equal(alone.theta[0], together.theta[k])
        assert alone.objective[0] == together.objective[k] and alone.iterations[0] == together.iterations[k]
        assert np.array_equal(alone.positions[0], together.positions[k])


def test_positions_and_targets_are_exact():
    x, th0 = _case(20, 0.02, 2, copies=2)
    res = project(SK, x, th0, "lm-fast", want_positions=True)
    assert np.array_equal(res.positions, forward_kinematics(SK, res.theta))
    rng = np.random.default_rng(3)
    std = rng.uniform(0.005, 0.03, x.shape[1])
    z = rng.standard_normal(x.shape)
    xo, r = project_offsets(SK, th0, std, z, "lm-fast", want_positions=True)
    assert np.array_equal(xo, end_effector_positions(SK, th0).reshape(len(th0), -1) + std * z)
    same = project(SK, xo, th0, "lm-fast", want_positions=True)
    assert np.array_equal(r.theta, same.theta) and np.array_equal(r.positions, same.positions)
    # other solvers: the same targets, then their own solve
    xl, rl = project_offsets(SK, th0, std, z, "lm")
    assert np.array_equal(xl, xo) and np.array_equal(rl.theta, project(SK, xo, th0, "lm").theta)
    # a spread of each particle's own (the per-limb prior): the same targets as NumPy's F + std ⊙ z
    std_n = std * rng.uniform(0.1, 2.0, x.shape)
    xn, rn = project_offsets(SK, th0, std_n, z, "lm-fast")
    assert np.array_equal(xn, end_effector_positions(SK, th0).reshape(len(th0), -1) + std_n * z)
    assert np.array_equal(rn.theta, project(SK, xn, th0, "lm-fast").theta)
    with pytest.raises(ArgumentError, match=r"std must have shape \(45,\) or"):
        project_offsets(SK, th0, std[:-1], z, "lm-fast")


def test_agrees_with_lm_and_scipy_trf():
    x, th0 = _case(6, 0.005, 3)
    res = project(SK, x, th0, "lm-fast", gtol=1e-12, ftol=1e-15, max_iter=300)
    lm = project(SK, x, th0, "lm", gtol=1e-12, ftol=1e-15, max_iter=300)
    np.testing.assert_allclose(res.objective, lm.objective, rtol=1e-6)
    for k in range(len(x)):
        def fun(q):
            return end_effector_positions(SK, q).ravel() - x[k]

        def jac(q):
            return end_effector_jacobian(SK, q)[1]

        ref = least_squares(fun, th0[k], jac=jac, bounds=(SK.lower, SK.upper), method="trf",
                            xtol=1e-15, ftol=1e-15, gtol=1e-15)
        assert res.objective[k] <= 2 * ref.cost * (1 + 1e-6) + 1e-15
        assert res.objective[k] == pytest.approx(2 * ref.cost, rel=1e-3)


def test_active_bound_satisfies_kkt():
    th0 = MOTION.theta[:1].copy()
    e = SK.dof_index("l_elbow.Rx")
    th0[0, e] = -0.3
    target = th0.copy()
    target[0, e] = 0.6  # beyond the +5° limit
    x = end_effector_positions(SK, target).reshape(1, -1)
    res = project(SK, x, th0, "lm-fast", gtol=1e-12, max_iter=500)
    assert res.theta[0, e] == pytest.approx(SK.upper[e])
    assert np.abs(projected_gradient(SK, x, res.theta)).max() < 1e-6


def test_zero_noise_is_fixed_point():
    x, th0 = _case(5, 0.0, 4)
    res = project(SK, x, th0, "lm-fast")
    np.testing.assert_allclose(res.theta, th0, atol=1e-9)
    assert np.all(res.iterations <= 1)


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), noise=st.floats(1e-4, 0.1), copies=st.integers(1, 3))
def test_property_within_limits_never_worse_and_matches_reference(seed, noise, copies):
    x, th0 = _case(4, noise, seed, copies)
    a = project(SK, x, th0, "lm-fast", max_iter=40)
    b = project(SK, x, th0, "lm-fast", backend="numpy", max_iter=40)
    assert np.all(SK.within_limits(a.theta, atol=0.0))
    f0 = np.sum((x - end_effector_positions(SK, th0).reshape(len(x), -1)) ** 2, axis=1)
    assert np.all(a.objective <= f0 + 1e-15)
    # The kernel's envelope Cholesky and the reference's LAPACK solve differ in the last digits, which an
    # ill-conditioned step (a flat valley, small damping) amplifies, and the two may then stop, converged
    # or at max_iter, at different points of the valley. Over 600 random cases: the median particle agrees
    # to 1.5e-11 relative, the 99th percentile to 2e-6, the worst to 1.5 %, and never more than one particle
    # in eight is beyond 1e-6. test_kernel_equals_reference pins well-conditioned cases tightly. Where one
    # stops early the other may go on down the valley: Hypothesis found the reference stopped (converged) at
    # step 16 and the kernel, at 40, 9.6 % lower (seed 2090833, noise 0.0742, copies 3). So the kernel may be
    # better than the reference by any margin, never worse by more than 5 %.
    rel = np.abs(a.objective - b.objective) / np.maximum(b.objective, 1e-13)
    worse = (a.objective - b.objective) / np.maximum(b.objective, 1e-13)
    assert np.mean(rel <= 1e-6) >= 0.75 and np.all(worse <= 0.05), rel


def test_prior_samples_stay_within_one_percent_of_the_converged_objective():
    # the claim the prior's looser tolerances rest on: over the projected prior's own samples the
    # objective is on average within 1 % of a tight solve's
    prior = ProjectedPrior.from_positions(SK, forward_kinematics(SK, MOTION.theta)[:, SK.end_effectors])
    assert prior.solver == "lm-fast"
    rng = np.random.default_rng(5)
    th = np.repeat(MOTION.theta[rng.integers(0, MOTION.n_frames, 40)], 5, axis=0)
    z = rng.standard_normal((len(th), 3 * SK.n_end_effectors))
    gaps = {}
    for solver in ("lm-fast", "lm"):
        p = prior.with_solver(solver)
        x, info = project_offsets(SK, th, prior.std, z, solver, **p.solver_options)
        tight = project(SK, x, th, "lm", gtol=1e-12, ftol=1e-15, max_iter=300)
        gaps[solver] = (info.objective - tight.objective) / tight.objective
    # the prior's ftol = 1e-2 stops when the model expects no step to gain 1 % more: on average and for
    # nine samples in ten the objective is within 1 % of the converged one (here: mean 0.48 %, median
    # 0.20 %, 90th percentile 0.79 %; the exact lm at its ftol = 1e-6 on the actual decrease: 0.15 %)
    fast = gaps["lm-fast"]
    assert fast.mean() < 0.01 and np.median(fast) < 0.005 and np.percentile(fast, 90) < 0.01
    assert np.all(fast > -1e-9) and np.all(gaps["lm"] > -1e-9)  # never below the converged objective


def test_prior_sample_and_sample_positions_draw_the_same():
    prior = ProjectedPrior.from_positions(SK, forward_kinematics(SK, MOTION.theta)[:, SK.end_effectors])
    th = np.repeat(MOTION.theta[:4], 3, axis=0)
    a = prior.sample(th, np.random.default_rng(6))
    b, pos = prior.sample_positions(th, np.random.default_rng(6))
    assert np.array_equal(a, b) and np.array_equal(pos, forward_kinematics(SK, b))
    # the exact solver draws the same targets from the same stream
    x = prior.draw_targets(th, np.random.default_rng(6))
    lm = prior.with_solver("lm").sample(th, np.random.default_rng(6))
    assert np.array_equal(lm, project(SK, x, th, "lm", **prior.with_solver("lm").solver_options).theta)
