"""A likelihood on an evenly spread share of the points (observation/subsample.py), against its plain loop."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack.core.humans import default_human
from artrack.errors import ArgumentError
from artrack.observation.likelihood import HalfCylinderLikelihood
from artrack.observation.subsample import (SubsampledLikelihood, reference_log_likelihood, spread_indices,
                                           subsample_points)
from artrack.priors.trunk import TrunkPrior, TrunkWeighted
from artrack.simulation.sensor import StereoCamera, simulate_points

HUMAN = default_human()
CAMERA = StereoCamera()


def _lik():
    return HalfCylinderLikelihood(HUMAN, CAMERA.position, sigma=0.1, tau=0.25)


def _poses(n=5, seed=0):
    rng = np.random.default_rng(seed)
    return HUMAN.clip(HUMAN.zero_pose()[None, :] + 0.1 * rng.standard_normal((n, HUMAN.n_dof)))


def _cloud(n=300):
    return simulate_points(HUMAN, HUMAN.zero_pose(), CAMERA, np.random.default_rng(1), n)


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 400), st.integers(1, 400))
def test_spread_indices_are_increasing_distinct_and_all_when_enough(n, k):
    idx = spread_indices(n, k)
    assert len(idx) == min(n, k)
    assert np.all(np.diff(idx) > 0) and (len(idx) == 0 or (idx[0] == 0 and idx[-1] < n))
    if k >= n:
        assert idx.tolist() == list(range(n))


def test_subsample_points_keeps_every_point_up_to_the_limit():
    P = _cloud(120)
    kept, scale = subsample_points(P, 120)
    assert scale == 1.0 and np.array_equal(kept, P)
    kept, scale = subsample_points(P, 50)
    assert len(kept) == 50 and scale == 120 / 50 and np.array_equal(kept, P[spread_indices(120, 50)])


@pytest.mark.parametrize("max_points", [40, 299, 300, 1000])
def test_the_subsampled_likelihood_is_the_plain_loop(max_points):
    lik, th, P = _lik(), _poses(), _cloud()
    fast = SubsampledLikelihood(lik, max_points).log_likelihood(th, P)
    np.testing.assert_allclose(fast, reference_log_likelihood(lik, th, P, max_points), rtol=1e-9, atol=1e-9)
    if max_points >= len(P):  # every point: the likelihood itself, bit for bit
        assert np.array_equal(fast, lik.log_likelihood(th, P))


def test_a_static_pose_prior_is_added_once_unscaled():
    trunk = TrunkPrior(("spine.Rx", "spine.Rz", "spine.Ry"), np.zeros(3), np.array([0.1, 0.2, 0.4]))
    lik = TrunkWeighted(_lik(), trunk, HUMAN)
    th, P = _poses(), _cloud()
    sub = SubsampledLikelihood(lik, 60)
    prior = lik.log_likelihood(th, P[:0])
    assert np.all(prior < 0)  # the poses are off the prior's mean: its term is not zero
    kept, scale = subsample_points(P, 60)
    np.testing.assert_allclose(sub.log_likelihood(th, P), scale * lik.data.log_likelihood(th, kept) + prior,
                               rtol=1e-12)
    np.testing.assert_allclose(sub.log_likelihood(th, P), reference_log_likelihood(lik, th, P, 60), rtol=1e-9)


def test_it_ranks_poses_as_the_whole_cloud_does():
    lik, th, P = _lik(), _poses(20), _cloud(600)
    full = lik.log_likelihood(th, P)
    sub = SubsampledLikelihood(lik, 200).log_likelihood(th, P)
    assert np.corrcoef(full, sub)[0, 1] > 0.95 and int(np.argmax(sub)) == int(np.argmax(full))


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "many"])
def test_a_bad_point_count_names_it(bad):
    with pytest.raises((ArgumentError, TypeError, ValueError), match="max_points"):
        SubsampledLikelihood(_lik(), bad)
