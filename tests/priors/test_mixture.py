"""The multiple-model prior: each particle moves by one component's statistics, and the filter picks."""

from __future__ import annotations

import json

import numpy as np
import pytest

from artrack.core.humans import default_human, default_motion
from artrack.core.motion import Motion
from artrack.errors import ArgumentError, LibraryError
from artrack.filter import Tracker
from artrack.priors import AngularPrior, ConstantVelocityPrior
from artrack.priors.state.dynamics import root_dofs
from artrack.priors.library.pooled import prepare_training, save_library
from artrack.priors.library.mixture import MixtureLibrary, fit_mixture, save_mixture
from artrack.priors.state.mixture import MixturePrior
from artrack.priors.library.files import load_prior_library

MODEL = default_human()
D = MODEL.n_dof


def _angular(std):
    return AngularPrior(MODEL, np.full(D, std ** 2))


def test_labels_start_even_and_each_component_moves_its_own_particles():
    quiet, loud = _angular(1e-4), _angular(0.3)
    mix = MixturePrior([quiet, loud], switching=0.0)
    start = np.repeat(MODEL.zero_pose()[None], 400, axis=0)
    state = mix.init_state(start, np.random.default_rng(0))
    assert state.shape == (400, 1)
    np.testing.assert_array_equal(np.bincount(mix.labels(state)), [200, 200])
    theta, state2 = mix.sample_state(start, state, np.random.default_rng(1))
    np.testing.assert_array_equal(state2, state)  # no switching: labels kept
    step = np.abs(theta - start).max(axis=1)
    labels = mix.labels(state)
    assert step[labels == 0].max() < 0.01 < step[labels == 1].min()


def test_one_component_is_that_prior_bit_for_bit():
    p = _angular(0.05)
    mix = MixturePrior([p], switching=0.3)
    start = np.repeat(MODEL.zero_pose()[None], 50, axis=0)
    state = mix.init_state(start, np.random.default_rng(0))
    a, _ = mix.sample_state(start, state, np.random.default_rng(7))
    b = p.sample(start, np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)


def test_switching_moves_the_expected_share_of_labels():
    mix = MixturePrior([_angular(1e-3)] * 4, switching=0.2)
    start = np.repeat(MODEL.zero_pose()[None], 20000, axis=0)
    state = mix.init_state(start, np.random.default_rng(0))
    _, after = mix.sample_state(start, state, np.random.default_rng(1))
    changed = np.mean(mix.labels(after) != mix.labels(state))
    assert changed == pytest.approx(0.2, abs=0.015)


def test_second_order_components_keep_their_velocities():
    C = root_dofs(MODEL)
    cvs = [ConstantVelocityPrior(_angular(1e-4), C, damping=1.0, spread=s, noise=0.0) for s in (0.0, 0.05)]
    mix = MixturePrior(cvs, switching=0.0)
    assert mix.state_dim == len(C) + 1
    start = np.repeat(MODEL.zero_pose()[None], 100, axis=0)
    state = mix.init_state(start, np.random.default_rng(0))
    labels = mix.labels(state)
    assert np.all(state[labels == 0, :-1] == 0) and np.all(np.abs(state[labels == 1, :-1]).max(axis=1) > 0)
    theta, state2 = mix.sample_state(start, state, np.random.default_rng(1))
    np.testing.assert_allclose(state2[:, :-1], state[:, :-1])  # constant velocity, no noise
    np.testing.assert_allclose(theta[:, C], start[:, C] + state[:, :-1], atol=1e-3)


class _PelvisLikelihood:
    """log p = −|pelvis − target|² / (2 · 1 cm²): a likelihood that only sees where the root is."""

    def __init__(self, target):
        self.target = np.asarray(target, float)

    def log_likelihood(self, theta, points):
        return -np.sum((theta[:, :3] - self.target) ** 2, axis=1) / (2 * 0.01 ** 2)


def test_the_filter_selects_the_component_that_explains_the_motion():
    """A root that walks 3 cm a frame: particles of the component that allows it take over."""
    still, moving = _angular(1e-4), AngularPrior(MODEL, np.where(np.arange(D) < 3, 0.03 ** 2, 1e-8))
    mix = MixturePrior([still, moving], switching=0.01)
    tr = Tracker(MODEL, mix, _PelvisLikelihood([0, 0, 0]), 200, np.random.default_rng(0), MODEL.zero_pose())
    for t in range(15):
        tr.likelihood = _PelvisLikelihood([0.03 * (t + 1), 0, 0])
        tr.step(np.zeros((1, 3)))
    assert np.mean(mix.labels(tr.state) == 1) > 0.9


def test_bad_mixtures_are_refused():
    with pytest.raises(ArgumentError, match="at least one component"):
        MixturePrior([])
    C = root_dofs(MODEL)
    with pytest.raises(ArgumentError, match="all first order or all second order"):
        MixturePrior([_angular(0.1), ConstantVelocityPrior(_angular(0.1), C, 1.0, 0.01)])
    with pytest.raises(ArgumentError, match="switching must be a probability"):
        MixturePrior([_angular(0.1)], switching=1.5)


@pytest.fixture(scope="module")
def mixture():
    a = prepare_training(default_motion(48), "a")
    m = default_motion(60)
    b = prepare_training(Motion(m.skeleton, m.theta * 0.5, m.frame_time), "b")
    return fit_mixture([a, b], calibrate=False, attribution=["built-in motion"])


def test_mixture_library_round_trip_and_prior(tmp_path, mixture):
    assert len(mixture.components) == 2 and mixture.n_clips == 2
    path = tmp_path / "mix.json"
    save_mixture(mixture, path)
    back = load_prior_library(path)
    assert isinstance(back, MixtureLibrary) and back.switching == mixture.switching
    for c, d in zip(mixture.components, back.components):
        assert c.variances == d.variances
    prior = back.make_prior("angular", MODEL)
    assert isinstance(prior, MixturePrior) and prior.n_components == 2
    assert back.source.startswith("mixture:") and "2 components" in back.source
    # a plain library file is read by the same loader
    save_library(mixture.components[0], tmp_path / "one.json")
    assert not isinstance(load_prior_library(tmp_path / "one.json"), MixtureLibrary)


def test_bad_mixture_files_name_the_file(tmp_path, mixture):
    path = tmp_path / "mix.json"
    save_mixture(mixture, path)
    good = json.loads(path.read_text())
    cases = {
        "not-json.json": "{",
        "no-format.json": json.dumps({"components": []}),
        "version.json": json.dumps({**good, "format_version": 99}),
        "empty.json": json.dumps({**good, "components": []}),
        "switching.json": json.dumps({**good, "switching": "often"}),
        "component.json": json.dumps({**good, "components": [{"format": "artrack-prior-library"}]}),
    }
    for name, text in cases.items():
        p = tmp_path / name
        p.write_text(text)
        with pytest.raises(LibraryError, match=name):
            load_prior_library(p)
