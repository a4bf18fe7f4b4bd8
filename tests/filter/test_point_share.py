"""The layers and the recovery weighing a share of the points (AnnealSettings.max_points,
BodyPartRecovery(max_points)): every point where it matters, the plain form where the cloud is small."""

import numpy as np
import pytest

from artrack.core.humans import default_human
from artrack.errors import ArgumentError
from artrack.filter import Tracker
from artrack.filter.annealed import AnnealSettings
from artrack.filter.recovery import BodyPartRecovery
from artrack.observation.likelihood import HalfCylinderLikelihood
from artrack.priors import AngularPrior
from artrack.simulation.sensor import StereoCamera, simulate_points

HUMAN = default_human()
CAMERA = StereoCamera()


class CountingLikelihood:
    """The half-cylinder likelihood, recording how many points each call weighed."""

    def __init__(self):
        self.lik = HalfCylinderLikelihood(HUMAN, CAMERA.position, sigma=0.1, tau=0.25)
        self.sizes = []

    def log_likelihood(self, theta, points):
        self.sizes.append(len(points))
        return self.lik.log_likelihood(theta, points)


def _truth():
    th = HUMAN.zero_pose().copy()
    th[HUMAN.dof_index("r_shoulder.Rz")] = -0.8
    return th


def _cloud(n=300, seed=0):
    return simulate_points(HUMAN, _truth(), CAMERA, np.random.default_rng(seed), n)


def _tracker(lik, anneal_points, recovery=None):
    prior = AngularPrior(HUMAN, np.full(HUMAN.n_dof, 0.03))
    return Tracker(HUMAN, prior, lik, 40, np.random.default_rng(3), HUMAN.zero_pose(), layers=3,
                   anneal_points=anneal_points, recovery=recovery)


@pytest.mark.parametrize("bad", [0, -1, 1.5, True])
def test_a_bad_point_count_is_an_argument_error(bad):
    with pytest.raises(ArgumentError, match="max_points"):
        AnnealSettings(3, max_points=bad)


def test_layers_with_a_limit_above_the_cloud_are_the_plain_layers_bit_for_bit():
    P = _cloud()
    plain, limited = _tracker(CountingLikelihood(), None), _tracker(CountingLikelihood(), len(P))
    for _ in range(3):
        a, b = plain.step(P), limited.step(P)
        assert np.array_equal(a.theta, b.theta)
    assert np.array_equal(plain.particles, limited.particles)


def test_intermediate_layers_weigh_the_share_and_the_final_weights_every_point():
    P, lik = _cloud(), CountingLikelihood()
    est = _tracker(lik, 100).step(P)
    # per frame: two intermediate layers on 100 points, the final weights and the estimate on all 300
    assert lik.sizes == [100, 100, 300, 300]
    assert est.log_likelihood == pytest.approx(float(lik.lik.log_likelihood(est.theta[None], P)[0]))


def test_a_recovery_with_a_limit_above_the_cloud_is_the_plain_recovery():
    P, lik = _cloud(), HalfCylinderLikelihood(HUMAN, CAMERA.position, sigma=0.1, tau=0.25)
    start = HUMAN.zero_pose()
    a = BodyPartRecovery(HUMAN, lik, n=6, layers=2, max_points=None).search(start, P, np.random.default_rng(1))
    b = BodyPartRecovery(HUMAN, lik, n=6, layers=2, max_points=len(P)).search(start, P, np.random.default_rng(1))
    assert np.array_equal(a[0], b[0]) and a[1] == b[1]


@pytest.mark.parametrize("seed", range(3))
def test_a_recovery_on_a_share_scores_its_result_on_every_point_and_never_ends_worse(seed):
    P, lik = _cloud(600, seed), CountingLikelihood()
    start = HUMAN.zero_pose()
    full = float(lik.lik.log_likelihood(start[None], P)[0])
    theta, score = BodyPartRecovery(HUMAN, lik, n=8, layers=2, max_points=150).search(
        start, P, np.random.default_rng(seed), full)
    assert score == pytest.approx(float(lik.lik.log_likelihood(theta[None], P)[0]))
    assert score >= full
    assert max(lik.sizes[:-1]) == 150 and lik.sizes[-1] in (150, 600)  # the searches on the share
    assert score > full + 1.0  # the raised arm is found from the share


def test_the_recovery_point_count_is_checked():
    with pytest.raises(ArgumentError, match="max_points"):
        BodyPartRecovery(HUMAN, HalfCylinderLikelihood(HUMAN, CAMERA.position), max_points=0)
