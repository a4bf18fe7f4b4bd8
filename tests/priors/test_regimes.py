"""Two regimes, moving (legs' velocity) and standing (root velocity), as one mixture (models/priors/regimes.py)."""

from __future__ import annotations

import numpy as np
import pytest

from artrack.core.humans import default_motion
from artrack.core.motion import Motion
from artrack.errors import ArgumentError
from artrack.priors import AngularPrior, ConstantVelocityPrior
from artrack.priors.library.pooled import fit_library, prepare_training
from artrack.priors.state.dynamics import velocity_scope_dofs
from artrack.priors.state.mixture import MixturePrior
from artrack.priors.library.regimes import REGIMES, RegimeLibrary, standing_component


@pytest.fixture(scope="module")
def libraries():
    a = prepare_training(default_motion(40), "a")
    m = default_motion(50)
    th = m.theta.copy()
    th[:, 0] += 0.03 * np.arange(len(th))  # walking 0.9 m/s along x
    b = prepare_training(Motion(m.skeleton, th, m.frame_time), "b")
    return (fit_library([a, b], calibrate=False, velocity="legs"), fit_library([a, b], calibrate=False),
            a.model)


def test_the_standing_component_keeps_its_root_velocity_and_zeroes_the_legs():
    from artrack.core.humans import default_human

    model = default_human()
    legs = velocity_scope_dofs(model, "legs")
    root = velocity_scope_dofs(model, "root")
    base = AngularPrior(model, np.full(model.n_dof, 1e-4))
    cv = ConstantVelocityPrior(base, root, [0.9, 0.8, 0.9, 0.7], [0.01, 0.02, 0.03, 0.04], [1e-3, 2e-3, 3e-3, 4e-3])
    got = standing_component(cv, legs)
    assert got.dofs.tolist() == legs.tolist() and got.base is base
    where = {int(d): j for j, d in enumerate(legs)}
    for j, d in enumerate(root):
        k = where[int(d)]
        assert (got.damping[k], got.spread[k], got.noise[k]) == (cv.damping[j], cv.spread[j], cv.noise[j])
    others = [where[int(d)] for d in legs if d not in root]
    assert not np.any(got.damping[others]) and not np.any(got.spread[others]) and not np.any(got.noise[others])
    # one standing step drops any legs' velocity it was given
    v = np.ones((3, got.state_dim))
    _, v1 = got.sample_state(np.repeat(model.zero_pose()[None], 3, axis=0), v, np.random.default_rng(0))
    np.testing.assert_array_equal(v1[:, others], 0.0)
    with pytest.raises(ArgumentError):
        standing_component(got, root)  # the legs' columns are not among the root's


def test_the_library_makes_a_two_component_mixture_of_one_state_size(libraries):
    moving, standing, model = libraries
    lib = RegimeLibrary(moving, standing)
    prior = lib.make_prior("projected", model, dynamics="constant-velocity")
    assert isinstance(prior, MixturePrior) and prior.names == REGIMES
    mov, sta = prior.components
    want = moving.make_prior("projected", model, dynamics="constant-velocity")
    assert mov.dofs.tolist() == sta.dofs.tolist() == want.dofs.tolist()
    np.testing.assert_array_equal(mov.base.std, want.base.std)
    np.testing.assert_array_equal(sta.base.std,
                                  standing.make_prior("projected", model, dynamics="constant-velocity").base.std)
    assert prior.state_dim == want.state_dim + 1
    # the random walk has no velocity to choose by: the standing library's prior
    rw = lib.make_prior("angular", model)
    np.testing.assert_array_equal(rw.std, standing.make_prior("angular", model).std)
    assert lib.source == "regimes:artrack-" + standing.provenance["artrack_version"] + " (moving and standing, 2 clips)"


def test_libraries_of_two_skeletons_or_rates_are_refused(libraries):
    from dataclasses import replace

    moving, standing, _ = libraries
    with pytest.raises(ArgumentError):
        RegimeLibrary(moving, replace(standing, frame_time=standing.frame_time / 2))
    with pytest.raises(TypeError):
        RegimeLibrary(moving, "standing.json")


def _cloud(n=400, seed=0):
    return np.random.default_rng(seed).normal([0.0, 1.0, 3.0], [0.2, 0.5, 0.1], (n, 3))


def test_the_start_speed_is_the_posterior_mean_of_the_clouds_displacement(libraries):
    from artrack.priors.library.regimes import start_speed
    from artrack.priors.state.start import cloud_step

    moving, _, model = libraries
    cv = moving.make_prior("angular", model, dynamics="constant-velocity")
    z0 = _cloud()
    z1 = z0 + [0.03, 0.5, -0.04]  # 5 cm horizontally; the height is not a speed
    d, r2 = cloud_step(z0, z1)
    names = [model.dof_names[i] for i in cv.dofs]
    gains = [cv.spread[names.index(f"{model.dof_names[0].rsplit('.', 1)[0]}.T{a}")] ** 2 for a in "xz"]
    gains = [s2 / (s2 + r2[i]) for s2, i in zip(gains, (0, 2))]
    want = np.hypot(gains[0] * d[0], gains[1] * d[2]) / 0.04
    assert start_speed(cv, z0, z1, 0.04) == pytest.approx(want, rel=1e-12)
    assert start_speed(cv, z0[:3], z1, 0.04) is None


def test_the_regime_is_chosen_by_the_walking_speed(libraries):
    from artrack.priors.library.regimes import WALKING_SPEED

    moving, standing, model = libraries
    lib = RegimeLibrary(moving, standing)
    z0 = _cloud(2000)
    assert lib.at_start(model, z0, z0, 1 / 30)[0] == "standing"
    assert lib.at_start(model, z0, z0 + [0.05, 0.0, 0.0], 1 / 30)[0] == "moving"  # 1.5 m/s
    name, speed = lib.at_start(model, z0, z0 + [0.05, 0.0, 0.0], 1 / 30)
    assert speed > WALKING_SPEED and lib.regime(name) is moving
    assert lib.at_start(model, z0[:2], z0[:2], 1 / 30) == ("standing", None)
    with pytest.raises(ArgumentError):
        lib.regime("running")
    with pytest.raises(ArgumentError):
        RegimeLibrary(moving, standing, choice="vote")


def test_a_regimes_file_round_trips(libraries, tmp_path):
    from artrack.priors.library.files import load_prior_library
    from artrack.priors.library.regimes import save_regimes

    moving, standing, _ = libraries
    path = tmp_path / "r.json"
    save_regimes(RegimeLibrary(moving, standing, switching=0.02), path)
    back = load_prior_library(path)
    assert isinstance(back, RegimeLibrary) and back.switching == 0.02 and back.path == str(path)
    assert back.moving.velocity == moving.velocity and back.standing.variances == standing.variances
