"""The compiled coverage and free-space charges (search/_coverage_numba.py) against the KD-tree reference."""

import numpy as np
import pytest

from artrack.core.kinematics import forward_kinematics
from artrack.initialisation.start import scaled_human
from artrack.observation.likelihood import HalfCylinderLikelihood
from artrack.search.annealing import SearchScore
from artrack.simulation.sensor import StereoCamera, simulate_points


def _samples(score, theta):
    pos = forward_kinematics(score.model, theta)
    b = score.model.bones
    a, e = pos[:, b[:, 0]], pos[:, b[:, 1]]
    return a[:, :, None, :] + score.t[None, None, :, None] * (e - a)[:, :, None, :]


@pytest.mark.parametrize("skin", ["half", "full"])
def test_the_compiled_charges_equal_the_kd_tree_reference(skin):
    m = scaled_human(1.7)
    cam = StereoCamera.from_look_at((0.4, 1.4, 3.0), (0.0, 1.0, 0.0))
    rng = np.random.default_rng(3)
    truth = m.zero_pose()
    truth[m.dof_index("pelvis.Ty")] = 0.95
    P = simulate_points(m, truth, cam, rng, 300)
    score = SearchScore(m, HalfCylinderLikelihood(m, cam.centre, sigma=0.03, tau=0.10, skin=skin))
    # poses near the truth (most samples on the skin) and far from it (samples in front of the points, behind
    # them, out of reach): every branch of the charges
    theta = np.repeat(truth[None], 40, axis=0)
    theta[:, m.dof_index("pelvis.Tx")] += rng.normal(0, 0.15, 40)
    theta[:, m.dof_index("pelvis.Tz")] += rng.normal(0, 0.3, 40)
    theta[:, m.dof_index("l_shoulder.Rx")] = rng.uniform(-3.0, 0.5, 40)
    theta = m.clip(theta)
    S = _samples(score, theta)
    fast, ref = score.sample_charges(S, P), score.sample_charges_reference(S, P)
    assert fast.shape == S.shape[:3]
    np.testing.assert_allclose(fast, ref, rtol=1e-9, atol=1e-9)
    assert np.any(ref == 0) and np.any(ref > 0)
    if skin == "half":  # some samples were seen through: the free-space term is exercised
        cov = SearchScore(m, HalfCylinderLikelihood(m, cam.centre, sigma=0.03, tau=0.10, skin="full"))
        assert np.any(score.sample_charges_reference(S, P) > cov.sample_charges_reference(S, P) + 1e-9)


def test_the_score_uses_the_compiled_charges():
    m = scaled_human(1.7)
    cam = StereoCamera.from_look_at((0.0, 1.4, 3.0), (0.0, 1.0, 0.0))
    truth = m.zero_pose()
    truth[m.dof_index("pelvis.Ty")] = 0.95
    P = simulate_points(m, truth, cam, np.random.default_rng(0), 300)
    score = SearchScore(m, HalfCylinderLikelihood(m, cam.centre, sigma=0.03, tau=0.10, skin="half"))
    theta = np.repeat(truth[None], 5, axis=0)
    theta[:, m.dof_index("pelvis.Tx")] += np.linspace(-0.2, 0.2, 5)
    fast = score.log_likelihood(theta, P)
    score.sample_charges = score.sample_charges_reference  # the plain path, on this instance only
    np.testing.assert_allclose(fast, score.log_likelihood(theta, P), rtol=1e-12, atol=1e-9)
