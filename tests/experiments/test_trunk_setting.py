"""TrackConfig.trunk: the library's trunk prior in the weights of a track, none in the paper's protocol."""

import dataclasses

import numpy as np
import pytest

from artrack.errors import ArgumentError
from artrack.experiments.run import TrackConfig, prepare_clip, run_tracking, trunk_prior, weigh_trunk
from artrack.models.priors.library import fit_library, prepare_training
from artrack.models.priors.trunk import TrunkWeighted, fit_trunk


@pytest.fixture(scope="module")
def clip():
    return prepare_clip(None, 4, points=300)


@pytest.fixture(scope="module")
def library():
    from artrack.core.humans import default_motion

    return fit_library([prepare_training(default_motion(40), "a")], calibrate=False)


def test_which_trunk_prior_a_track_gets(clip, library):
    assert TrackConfig().trunk == "auto"
    assert trunk_prior(TrackConfig(), None, clip=clip) is None                        # the paper's protocol
    assert trunk_prior(TrackConfig(trunk="off"), library, clip=clip) is None
    np.testing.assert_allclose(trunk_prior(TrackConfig(), library).mean, library.trunk_prior.mean)
    on = trunk_prior(TrackConfig(trunk="on"), None, clip=clip)                        # fitted to the clip
    np.testing.assert_allclose(on.std, fit_trunk(clip.model, [clip.theta]).std)
    old = dataclasses.replace(library, trunk=None)                                    # a file from before
    assert trunk_prior(TrackConfig(), old) is None
    with pytest.raises(ArgumentError, match="trunk"):
        TrackConfig(trunk="sometimes")


def test_weighing_needs_the_trunks_dofs(clip, library):
    lik = object()
    assert weigh_trunk(lik, None, clip.model) is lik
    assert isinstance(weigh_trunk(_Lik(), library.trunk_prior, clip.model), TrunkWeighted)
    other = clip.model.replace(dof_names=tuple(n.replace("spine.", "waist.") for n in clip.model.dof_names))
    assert weigh_trunk(lik, library.trunk_prior, other) is lik


class _Lik:
    def log_likelihood(self, theta, points):
        return np.zeros(len(np.atleast_2d(theta)))


def test_the_trunk_prior_is_recorded_and_changes_the_weights(clip, library):
    r = run_tracking(clip, TrackConfig(particles=8), 0, library=library, warm_up=False)
    t = r.metrics["trunk_prior"]
    assert t["dofs"] == ["spine.Rx", "spine.Rz", "spine.Ry", "l_hip.Rz", "l_hip.Ry", "r_hip.Rz", "r_hip.Ry"]
    np.testing.assert_allclose(t["std_rad"], np.round(library.trunk_prior.std, 4))
    off = run_tracking(clip, TrackConfig(particles=8, trunk="off"), 0, library=library, warm_up=False)
    assert off.metrics["trunk_prior"] is None
    assert not np.array_equal(r.theta, off.theta)
    paper = run_tracking(clip, TrackConfig(particles=8), 0, warm_up=False)
    assert paper.metrics["trunk_prior"] is None
