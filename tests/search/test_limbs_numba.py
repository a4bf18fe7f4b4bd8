"""The compiled per-group weights of grouped_anneal (search/_limbs_numba.py) against the NumPy form."""

import numpy as np
import pytest

from artrack.search.limbs import _fast_group_weights, _group_weights


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("shape", [(1, 2), (7, 24), (12, 5)])
def test_the_kernels_weights_are_the_numpy_forms(seed, shape):
    rng = np.random.default_rng(seed)
    ll = rng.normal(0.0, 10.0 ** rng.uniform(-1, 3), shape)
    ll[0, -1] = -np.inf  # a particle nothing explains
    np.testing.assert_allclose(_fast_group_weights(ll, 0.5), _group_weights(ll, 0.5), rtol=0, atol=1e-12)
    assert _fast_group_weights(ll, 0.5)[0, -1] == 0.0


def test_equal_scores_give_equal_weights():
    W = _fast_group_weights(np.zeros((3, 8)), 0.5)
    np.testing.assert_allclose(W, np.full((3, 8), 1 / 8), atol=1e-15)
