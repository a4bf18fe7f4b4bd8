"""Projection θ = argmin ‖x − F(θ)‖², l ≤ θ ≤ u: kernels vs references, optimality, scipy, input checks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import least_squares

from artrack.core.humans import default_human, default_motion
from artrack.core.kinematics import end_effector_jacobian, end_effector_positions
from artrack.manifold.projection import project, projected_gradient

SK = default_human()
MOTION = default_motion()


def _case(n, noise, seed):
    rng = np.random.default_rng(seed)
    th0 = MOTION.theta[rng.integers(0, MOTION.n_frames, n)]
    F = end_effector_positions(SK, th0).reshape(n, -1)
    return F + noise * rng.standard_normal(F.shape), th0


@pytest.mark.parametrize("method", ["lm", "steepest"])
def test_kernel_equals_reference(method):
    x, th0 = _case(40, 0.01, 0)
    kw = {"max_iter": 60} if method == "steepest" else {}
    a = project(SK, x, th0, method, backend="numba", **kw)
    b = project(SK, x, th0, method, backend="numpy", **kw)
    np.testing.assert_allclose(a.objective, b.objective, rtol=1e-7, atol=1e-14)
    # angles agree up to flat directions: a twist about a straight limb (neck under the head, an
    # upper arm whose elbow sits at its straight limit) moves no end-effector, so round-off may
    # leave it anywhere along that direction; compare the angles whose column of J is not flat
    _, J = end_effector_jacobian(SK, b.theta)
    determined = np.linalg.norm(J, axis=1) > 1e-2  # (N, D): the DoF moves some end-effector
    np.testing.assert_allclose(np.where(determined, a.theta, 0.0), np.where(determined, b.theta, 0.0), atol=1e-4)
    np.testing.assert_allclose(end_effector_positions(SK, a.theta), end_effector_positions(SK, b.theta),
                               atol=1e-8)
    assert np.mean(a.iterations == b.iterations) >= 0.9


def test_fast_objective_not_above_reference():
    x, th0 = _case(30, 0.01, 1)
    fast = project(SK, x, th0, "lm")
    ref = project(SK, x, th0, "steepest", max_iter=3000)
    assert np.all(fast.objective <= ref.objective * (1 + 1e-9))
    assert np.median(fast.iterations) <= 12 and fast.converged.mean() >= 0.8


def test_projected_gradient_vanishes_at_solution():
    x, th0 = _case(30, 0.02, 2)
    res = project(SK, x, th0, "lm", gtol=1e-11, max_iter=500)
    pg = projected_gradient(SK, x, res.theta)
    # from ~1e-1 at the start; near a straight limb GN converges only linearly, hence not 1e-11
    assert np.abs(pg).max() < 1e-6
    assert np.all(SK.within_limits(res.theta, atol=0.0))


def test_active_bound_satisfies_kkt():
    # targets that ask the left elbow to bend backwards: the solution sits at its limit with the
    # gradient pointing out of the box, and the projected gradient is still zero
    th0 = MOTION.theta[:1].copy()
    e = SK.dof_index("l_elbow.Rx")
    th0[0, e] = -0.3
    target = th0.copy()
    target[0, e] = 0.6  # beyond the +5° limit
    x = end_effector_positions(SK, target).reshape(1, -1)
    res = project(SK, x, th0, "lm", gtol=1e-12, max_iter=500)
    assert res.theta[0, e] == pytest.approx(SK.upper[e])
    assert np.abs(projected_gradient(SK, x, res.theta)).max() < 1e-6


def test_agrees_with_scipy_trf():
    x, th0 = _case(6, 0.005, 3)
    res = project(SK, x, th0, "lm", gtol=1e-12, ftol=1e-15, max_iter=200)
    for k in range(len(x)):
        def fun(q):
            return end_effector_positions(SK, q).ravel() - x[k]

        def jac(q):
            return end_effector_jacobian(SK, q)[1]

        ref = least_squares(fun, th0[k], jac=jac, bounds=(SK.lower, SK.upper), method="trf",
                            xtol=1e-15, ftol=1e-15, gtol=1e-15)
        assert res.objective[k] <= 2 * ref.cost * (1 + 1e-6) + 1e-15
        assert res.objective[k] == pytest.approx(2 * ref.cost, rel=1e-3)
        np.testing.assert_allclose(end_effector_positions(SK, res.theta[k]),
                                   end_effector_positions(SK, ref.x), atol=1e-5)


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), noise=st.floats(1e-4, 0.1), method=st.sampled_from(["lm", "steepest"]))
def test_property_within_limits_and_kernel_matches(seed, noise, method):
    x, th0 = _case(8, noise, seed)
    a = project(SK, x, th0, method, max_iter=40)
    b = project(SK, x, th0, method, backend="numpy", max_iter=40)
    assert np.all(SK.within_limits(a.theta, atol=0.0))
    f0 = np.sum((x - end_effector_positions(SK, th0).reshape(len(x), -1)) ** 2, axis=1)
    assert np.all(a.objective <= f0 + 1e-15)  # never worse than the start
    np.testing.assert_allclose(a.objective, b.objective, rtol=1e-6, atol=1e-13)


def test_zero_noise_is_fixed_point():
    x, th0 = _case(5, 0.0, 4)
    res = project(SK, x, th0)
    np.testing.assert_allclose(res.theta, th0, atol=1e-9)
    assert np.all(res.iterations <= 1)


def test_bad_input():
    x, th0 = _case(3, 0.01, 5)
    with pytest.raises(ValueError, match="x must have shape"):
        project(SK, x[:2], th0)
    bad = x.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match="x contains non-finite"):
        project(SK, bad, th0)
    with pytest.raises(ValueError, match="theta0"):
        project(SK, x, th0[:, :5])
    with pytest.raises(ValueError, match="method"):
        project(SK, x, th0, "newton")
    with pytest.raises(ValueError, match="unknown option"):
        project(SK, x, th0, tol=1)
    with pytest.raises(ValueError, match="max_iter"):
        project(SK, x, th0, max_iter=-1)
    with pytest.raises(ValueError, match="backend"):
        project(SK, x, th0, backend="cuda")
