"""Every stage of a filter step is timed (Tracker._timings), and the recovery reuses its searches' scores."""

import numpy as np

from artrack.core.humans import default_human
from artrack.filter import Tracker
from artrack.filter.recovery import BodyPartRecovery
from artrack.observation.likelihood import HalfCylinderLikelihood
from artrack.priors.projected import ProjectedPrior
from artrack.search.limbs import grouped_anneal
from artrack.simulation.sensor import StereoCamera, simulate_points

HUMAN = default_human()
CAMERA = StereoCamera()
LIK = HalfCylinderLikelihood(HUMAN, CAMERA.position, sigma=0.1, tau=0.25)
PRIOR = ProjectedPrior(HUMAN, np.full(3 * HUMAN.n_end_effectors, 0.03 ** 2))
CLOUD = simulate_points(HUMAN, HUMAN.zero_pose(), CAMERA, np.random.default_rng(0), 300)


def _tracker(**kw):
    return Tracker(HUMAN, PRIOR, LIK, 40, np.random.default_rng(1), HUMAN.zero_pose(), **kw)


def test_the_paper_filter_keeps_its_stages():
    est = _tracker().step(CLOUD)
    assert list(est.timings) == ["predict", "weigh", "estimate", "resample", "total"]


def test_layers_and_recovery_have_a_stage_each_in_every_frame():
    tr = _tracker(layers=3, recovery=BodyPartRecovery(HUMAN, LIK, n=4, layers=2))
    expected = ["predict", "weigh", "layers", "layer_1", "layer_1_weigh", "layer_2", "layer_2_weigh", "recovery",
                "estimate", "resample", "total"]
    for pts in (CLOUD, np.zeros((0, 3))):  # a frame without points runs neither: its stages are 0
        t = tr.step(pts).timings
        assert list(t) == expected
        assert all(v >= 0 for v in t.values())
        parts = t["predict"] + t["layers"] + t["weigh"] + t["recovery"] + t["estimate"] + t["resample"]
        assert abs(parts - t["total"]) < 1e-9
        assert t["layer_1_weigh"] <= t["layer_1"] and t["layer_1"] + t["layer_2"] <= t["layers"] + 1e-9
    assert t["layer_1"] == t["layer_2"] == t["recovery"] == 0.0


def test_grouped_anneal_returns_the_scores_the_likelihood_gives_its_winners():
    rng = np.random.default_rng(2)
    X = np.repeat(HUMAN.zero_pose()[None, None, :], 5, axis=1).repeat(3, axis=0)
    X[:, 1:] += 0.05 * rng.standard_normal(X[:, 1:].shape)
    state = rng.bit_generator.state
    fits, scores = grouped_anneal(HUMAN, LIK, CLOUD, X, rng, 3, return_scores=True)
    rng.bit_generator.state = state
    np.testing.assert_array_equal(grouped_anneal(HUMAN, LIK, CLOUD, X, rng, 3), fits)  # the same search
    np.testing.assert_array_equal(scores, LIK.log_likelihood(fits, CLOUD))
