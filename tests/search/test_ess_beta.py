"""The compiled β of the annealed layers (search/_limbs_numba.ess_beta) against search.annealing.beta_for_ess."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack.search._limbs_numba import ess_beta
from artrack.search.annealing import beta_for_ess


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(2, 600), st.floats(0.01, 500.0), st.sampled_from([0.3, 0.5, 0.8]))
def test_ess_beta_equals_the_numpy_bisection(seed, n, spread, alpha):
    rng = np.random.default_rng(seed)
    ll = rng.normal(0.0, spread, n)
    ll[rng.random(n) < 0.1] = -np.inf
    ll[0] = 0.0  # one finite at least
    for cap in (1.0, None):
        ref, _ = beta_for_ess(ll, alpha, max_beta=cap)
        got = ess_beta(ll, alpha, 0.0 if cap is None else cap)
        assert got == pytest.approx(ref, rel=1e-9, abs=0.0)


def test_a_flat_likelihood_keeps_the_cap_exactly():
    assert ess_beta(np.zeros(10), 0.5, 1.0) == 1.0
    assert ess_beta(np.array([0.0, -1e-3, -2e-3]), 0.5, 1.0) == 1.0
