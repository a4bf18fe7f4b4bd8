"""TrackConfig.trunk: the library's trunk prior in the weights of a track, none in the paper's protocol."""

import dataclasses

import numpy as np
import pytest

from artrack.errors import ArgumentError
from artrack.tracking.config import TrackConfig
from artrack.tracking.clip import prepare_clip
from artrack.tracking.run import run_tracking
from artrack.tracking.likelihood_settings import trunk_prior, weigh_trunk
from artrack.priors.library.pooled import fit_library, prepare_training
from artrack.priors.trunk import TrunkWeighted, fit_trunk, hip_dofs


@pytest.fixture(scope="module")
def clip():
    return prepare_clip(None, 4, points=300)


@pytest.fixture(scope="module")
def library():
    from artrack.core.humans import default_motion

    return fit_library([prepare_training(default_motion(40), "a")], calibrate=False)


def test_which_trunk_prior_a_track_gets(clip, library):
    assert TrackConfig.paper().trunk == "auto"
    assert trunk_prior(TrackConfig.paper(), None, clip=clip) is None                        # the paper's protocol
    assert trunk_prior(TrackConfig.paper(trunk="off"), library, clip=clip) is None
    np.testing.assert_allclose(trunk_prior(TrackConfig.paper(), library).mean, library.trunk_prior.mean)
    on = trunk_prior(TrackConfig.paper(trunk="on"), None, clip=clip)                        # fitted to the clip
    np.testing.assert_allclose(on.std, fit_trunk(clip.model, [clip.theta]).std)
    old = dataclasses.replace(library, trunk=None)                                    # a file from before
    assert trunk_prior(TrackConfig.paper(), old) is None
    with pytest.raises(ArgumentError, match="trunk"):
        TrackConfig.paper(trunk="sometimes")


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
    r = run_tracking(clip, TrackConfig.paper(particles=8), 0, library=library, warm_up=False)
    t = r.metrics["trunk_prior"]
    assert t["dofs"] == ["spine.Rx", "spine.Rz", "spine.Ry", "l_hip.Rz", "l_hip.Ry", "r_hip.Rz", "r_hip.Ry"]
    np.testing.assert_allclose(t["std_rad"], np.round(library.trunk_prior.std, 4))
    off = run_tracking(clip, TrackConfig.paper(particles=8, trunk="off"), 0, library=library, warm_up=False)
    assert off.metrics["trunk_prior"] is None
    assert not np.array_equal(r.theta, off.theta)
    paper = run_tracking(clip, TrackConfig.paper(particles=8), 0, warm_up=False)
    assert paper.metrics["trunk_prior"] is None


def test_the_hips_stance_is_the_librarys_unless_the_start_poses_is_asked_for(clip, library):
    assert TrackConfig.paper().stance == "library"
    model = clip.model
    hips = list(hip_dofs(model))
    start = model.clip(clip.theta[0]).copy()
    start[[model.dof_names.index(n) for n in hips]] = [0.05, -0.1, -0.05, 0.1]
    lib = library.trunk_prior
    own = trunk_prior(TrackConfig.paper(stance="start"), library, clip=clip, start=start)
    np.testing.assert_array_equal(own.mean_of(hips), [0.05, -0.1, -0.05, 0.1])
    np.testing.assert_array_equal(own.mean_of(["spine.Rx", "spine.Rz", "spine.Ry"]),
                                  lib.mean_of(["spine.Rx", "spine.Rz", "spine.Ry"]))
    np.testing.assert_array_equal(own.std, lib.std)
    stranger = trunk_prior(TrackConfig.paper(stance="start"), library, start=start, model=model)  # no clip: the clouds'
    np.testing.assert_array_equal(stranger.mean, own.mean)
    theirs = trunk_prior(TrackConfig.paper(), library, clip=clip, start=start)
    np.testing.assert_array_equal(theirs.mean, lib.mean)
    fitted = trunk_prior(TrackConfig.paper(trunk="on", stance="start"), None, clip=clip, start=start)  # the clip's, centred
    np.testing.assert_array_equal(fitted.mean_of(hips), [0.05, -0.1, -0.05, 0.1])
    with pytest.raises(ArgumentError, match="stance"):
        TrackConfig.paper(stance="wide")
    with pytest.raises(ArgumentError, match="model"):
        trunk_prior(TrackConfig.paper(stance="start"), library, start=start)  # a pose of which skeleton?


def test_a_track_centres_the_hips_on_its_start_pose(clip, library):
    model = clip.model
    hips = list(hip_dofs(model))
    theta = clip.theta.copy()
    theta[0, [model.dof_names.index(n) for n in hips]] += [0.1, 0.2, -0.1, -0.2]  # a stance the library lacks
    moved = dataclasses.replace(clip, theta=theta)
    r = run_tracking(moved, TrackConfig.paper(particles=8, stance="start"), 0, library=library, warm_up=False)
    t = dict(zip(r.metrics["trunk_prior"]["dofs"], r.metrics["trunk_prior"]["mean_rad"]))
    start = model.clip(theta[0])
    assert [t[n] for n in hips] == [round(float(start[model.dof_names.index(n)]), 4) for n in hips]
    assert [t[n] for n in hips] != [round(float(x), 4) for x in library.trunk_prior.mean_of(hips)]
    assert t["spine.Rx"] == round(float(library.trunk_prior.mean_of(["spine.Rx"])[0]), 4)
    assert r.metrics["config"]["stance"] == "start"
    theirs = run_tracking(moved, TrackConfig.paper(particles=8), 0, library=library, warm_up=False)
    assert theirs.metrics["trunk_prior"]["mean_rad"] == [round(float(x), 4) for x in library.trunk_prior.mean]
