"""The bone fit's batched Jacobian (initialisation/body_fit.py, _Problem.jacobian) against scipy's sparse 2-point
finite differences, its compiled tree walk and residuals against the numpy reference, and the fit of the two
paths (``fit_body(..., jacobian="batched" | "scipy")``)."""

import numpy as np
import pytest
from scipy.optimize._numdiff import approx_derivative, group_columns
from scipy.sparse import csr_array

from artrack.core.kinematics import forward_kinematics
from artrack.errors import ArgumentError
from artrack.initialisation._body_fit_numba import tree_positions
from artrack.initialisation.body_fit import PARAMETERS, _Problem, _Tree, builtin_parameters, fit_body
from artrack.initialisation.start import scaled_human


def _surface(model, theta, rng, n):
    """n points on the model's capsules in pose theta, a little noise."""
    pos = forward_kinematics(model, theta[None])[0]
    b = model.bones
    a, e = pos[b[:, 0]], pos[b[:, 1]]
    k = rng.integers(0, len(b), n)
    w = rng.normal(size=(n, 3))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    return a[k] + rng.random(n)[:, None] * (e - a)[k] + model.radii[k, None] * w + rng.normal(0, 0.01, (n, 3))


def _problem(seed, frames, points=60, poses_free=True, stature_sd=0.01):
    rng = np.random.default_rng(seed)
    h = float(rng.uniform(1.4, 1.9))
    m = scaled_human(h)
    poses = np.zeros((frames, m.n_dof))
    poses[:, m.dof_index("pelvis.Ty")] = 0.5 * h
    poses = m.clip(poses + rng.normal(0, 0.4, poses.shape))
    clouds = [_surface(m, th, rng, int(rng.integers(1, points + 1))) for th in poses]
    guess = m.clip(poses + rng.normal(0, 0.05, poses.shape))
    return _Problem(m, clouds, guess, h, stature_sd=stature_sd, poses_free=poses_free), rng


def _scipy_jacobian(pb, x):
    """What least_squares builds with jac_sparsity: approx_derivative, 2-point, the bounds, the groups."""
    J = approx_derivative(pb.residuals, x, method="2-point", bounds=(pb.lo, pb.hi),
                          sparsity=(pb.sparsity, group_columns(pb.sparsity)))
    return csr_array(J)


def _points(pb, rng):
    """x's: the start, a random point inside the bounds, and points with bounds active (some parameters and
    angles on, or within a step of, their bounds)."""
    yield pb.x0
    lo, hi = pb.lo, pb.hi
    fin = np.isfinite(lo) & np.isfinite(hi)
    x = pb.x0 + rng.normal(0, 0.02, pb.x0.shape)
    yield np.clip(x, lo, hi)
    x = pb.x0.copy()
    idx = np.flatnonzero(fin)
    up, down = rng.choice(idx, 6, replace=False), rng.choice(idx, 6, replace=False)
    x[up] = hi[up]
    x[down] = lo[down]
    yield x
    x = pb.x0.copy()
    x[idx[::2]] = hi[idx[::2]] - 1e-10  # inside, but nearer the bound than a step: shortened steps
    x[idx[1::2]] = lo[idx[1::2]] + 1e-10
    yield x


@pytest.mark.parametrize("seed,frames,poses_free", [(0, 3, True), (1, 1, True), (2, 2, True), (3, 3, False),
                                                    (4, 1, False), (5, 4, True)])
def test_the_batched_jacobian_is_scipys_finite_differences(seed, frames, poses_free):
    pb, rng = _problem(seed, frames, poses_free=poses_free)
    for x in _points(pb, rng):
        want = _scipy_jacobian(pb, x)
        got = pb.jacobian(x)
        assert isinstance(got, csr_array) and got.shape == want.shape == (pb.n_res, len(x))
        np.testing.assert_array_equal(got.indptr, want.indptr)
        np.testing.assert_array_equal(got.indices, want.indices)
        np.testing.assert_allclose(got.data, want.data, rtol=1e-9, atol=1e-9 * np.max(np.abs(want.data)))


def test_the_jacobian_evaluates_its_own_residuals_where_none_are_cached():
    pb, rng = _problem(7, 2)
    x = next(_points(pb, rng))
    pb.residuals(x + 0.01)  # a residual evaluation at another x: not this x's f
    want = _scipy_jacobian(pb, x)
    pb._last = (None, None)
    got = pb.jacobian(x)
    np.testing.assert_allclose(got.data, want.data, rtol=1e-9, atol=1e-9 * np.max(np.abs(want.data)))


def test_the_steps_are_scipys():
    from scipy.optimize._numdiff import _adjust_scheme_to_bounds, _compute_absolute_step

    pb, rng = _problem(8, 2)
    for x in _points(pb, rng):
        h = _compute_absolute_step(None, x, np.zeros(3), "2-point")
        want, _ = _adjust_scheme_to_bounds(x, h, 1, "1-sided", pb.lo, pb.hi)
        np.testing.assert_array_equal(pb.steps(x), want)


@pytest.mark.parametrize("seed,frames,poses_free,stature_sd", [(0, 3, True, 0.01), (1, 1, False, 0.01),
                                                               (2, 2, True, None)])
def test_the_compiled_residuals_equal_the_reference(seed, frames, poses_free, stature_sd):
    pb, rng = _problem(seed, frames, poses_free=poses_free, stature_sd=stature_sd)
    for x in _points(pb, rng):
        np.testing.assert_allclose(pb.residuals(x), pb.residuals_reference(x), rtol=1e-12, atol=1e-12)


def test_the_compiled_tree_walk_equals_the_reference():
    rng = np.random.default_rng(3)
    for h in (1.2, 1.75, 2.1):
        m = scaled_human(h)
        tree = _Tree(m, h)
        for n in (1, 2, 7):
            theta = m.clip(rng.normal(0, 0.7, (n, m.n_dof)))
            pos, R = forward_kinematics(m, theta, rotations=True)
            p = builtin_parameters(h) * rng.uniform(0.75, 1.33, len(PARAMETERS))
            off = tree.offsets(p)
            np.testing.assert_allclose(tree_positions(R, pos[:, 0], off, tree.parents),
                                       tree.positions(R, pos[:, 0], off), rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(tree.fast_radii(off), tree.radii(off), rtol=1e-12, atol=1e-12)
        # several offset sets, each walked with its own pose
        offs = np.array([tree.offsets(builtin_parameters(h) * rng.uniform(0.75, 1.33, 10)) for _ in range(3)])
        got = tree_positions(R, pos[:, 0], offs, tree.parents, [0, 6, 3], [2, 0, 1])
        for k, (i, o) in enumerate(zip([0, 6, 3], [2, 0, 1])):
            np.testing.assert_allclose(got[k], tree.positions(R[i:i + 1], pos[i:i + 1, 0], offs[o])[0],
                                       rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("seed,frames,poses_free", [(0, 3, True), (6, 2, False)])
def test_fit_body_batched_fits_what_the_scipy_path_fits(seed, frames, poses_free):
    pb, _ = _problem(seed, frames, points=80, poses_free=poses_free)
    args = (pb.model, pb.clouds, pb.fixed if pb.fixed is not None else pb.x0[10:].reshape(frames, -1), 1.7)
    new = fit_body(*args, max_nfev=8, poses_free=poses_free)
    old = fit_body(*args, max_nfev=8, poses_free=poses_free, jacobian="scipy")
    np.testing.assert_allclose([new.parameters[n] for n in PARAMETERS], [old.parameters[n] for n in PARAMETERS],
                               rtol=0, atol=1e-6)
    np.testing.assert_allclose(new.poses, old.poses, rtol=0, atol=1e-6)
    assert new.cost_after == pytest.approx(old.cost_after, rel=1e-6)
    assert new.cost_before == pytest.approx(old.cost_before, rel=1e-12)
    assert new.evaluations == old.evaluations


def test_fit_body_names_a_wrong_jacobian():
    m = scaled_human(1.7)
    with pytest.raises(ArgumentError, match="jacobian"):
        fit_body(m, [np.zeros((10, 3))], np.zeros((1, m.n_dof)), 1.7, jacobian="analytic")
