"""The bone fit's compiled residuals (initialisation/_body_fit_numba.py) against the numpy/KD-tree reference."""

import numpy as np

from artrack.initialisation._body_fit_numba import skin_residuals
from artrack.initialisation.body_fit import skin_residuals_reference


def test_the_compiled_skin_residuals_equal_the_reference():
    rng = np.random.default_rng(5)
    P = rng.uniform(-0.5, 0.5, (200, 3))
    a = rng.uniform(-0.4, 0.4, (15, 3))
    e = a + rng.normal(0, 0.2, (15, 3))
    e[3] = a[3]  # a degenerate (zero-length) bone
    r = rng.uniform(0.02, 0.1, 15)
    S = rng.uniform(-0.7, 0.7, (15, 5, 3))
    point, nn = skin_residuals(P, a, e, r, S)
    ref_point, ref_nn = skin_residuals_reference(P, a, e, r, S)
    assert point.shape == (200,) and nn.shape == (75,)
    np.testing.assert_allclose(point, ref_point, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(nn, ref_nn, rtol=1e-12, atol=1e-12)
