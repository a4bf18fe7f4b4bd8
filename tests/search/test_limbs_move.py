"""The compiled move of the grouped anneal (search/_limbs_numba.resample_diffuse) against the NumPy form."""

import numpy as np
import pytest

from artrack.core.humans import default_human
from artrack.search.limbs import _fast_group_weights, _fast_move, _group_weights, _move, grouped_anneal


def _case(seed, G=5, n=24):
    m = default_human()
    rng = np.random.default_rng(seed)
    D = m.n_dof
    lower = np.where(np.isfinite(m.lower), m.lower, -np.inf)
    upper = np.where(np.isfinite(m.upper), m.upper, np.inf)
    X = np.clip(rng.normal(0.0, 0.4, (G, n, D)), lower, upper)
    ll = rng.normal(0.0, 30.0, (G, n))
    ll[0, :3] = -np.inf  # particles no weight reaches
    mask = (rng.random((G, D)) < 0.4).astype(float)
    floor = np.where(m.dof_kind == 1, 0.005, 0.01)
    return X, ll, rng.random(G), rng.standard_normal((G, n, D)), floor, mask, lower, upper


@pytest.mark.parametrize("seed", range(8))
def test_the_compiled_move_equals_the_numpy_move(seed):
    X, ll, u, z, floor, mask, lower, upper = _case(seed)
    W = _group_weights(ll, 0.5)
    fast, ref = _fast_move(X, W, u, z, 0.6, floor, mask, lower, upper), _move(X, W, u, z, 0.6, floor, mask, lower,
                                                                                  upper)
    np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-12)
    held = mask[:, None, :] == 0  # the DoFs a group does not move are a resampled particle's own
    assert np.all((fast == ref)[np.broadcast_to(held, fast.shape)])
    assert np.all(fast >= lower) and np.all(fast <= upper)


def test_the_resampling_picks_the_same_particles_at_the_weights_edges():
    # one particle with all the weight, and weights equal: the systematic picks of both forms agree exactly
    X, ll, u, z, floor, mask, lower, upper = _case(0, G=2, n=8)
    W = np.zeros((2, 8))
    W[0, 5] = 1.0
    W[1] = 1.0 / 8
    z[:] = 0.0
    fast = _fast_move(X, W, u, z, 0.6, floor, mask, lower, upper)
    np.testing.assert_array_equal(fast, _move(X, W, u, z, 0.6, floor, mask, lower, upper))
    np.testing.assert_array_equal(fast[0], np.repeat(X[0, 5][None], 8, axis=0))
    np.testing.assert_array_equal(fast[1], X[1])


def test_the_fast_grouped_anneal_draws_the_same_numbers_and_ends_as_well():
    m = default_human()

    class Bowl:  # a smooth score: its best is the origin of the masked DoFs
        def log_likelihood(self, theta, points):
            return -np.sum(np.asarray(theta) ** 2, axis=1)

    rng = np.random.default_rng(4)
    X = np.repeat(np.clip(rng.normal(0, 0.3, m.n_dof), m.lower, m.upper)[None, None], 3, axis=0).repeat(16, axis=1)
    X[:, 1:] += rng.normal(0, 0.1, X[:, 1:].shape)
    mask = np.zeros((3, m.n_dof), bool)
    mask[np.arange(3), [5, 9, 12]] = True
    a, la = grouped_anneal(m, Bowl(), None, X, np.random.default_rng(1), 4, mask, return_scores=True, fast=True)
    b, lb = grouped_anneal(m, Bowl(), None, X, np.random.default_rng(1), 4, mask, return_scores=True, fast=False)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)
    np.testing.assert_allclose(la, lb, rtol=0, atol=1e-9)
    assert np.allclose(_fast_group_weights(np.zeros((1, 4)), 0.5), 0.25)
