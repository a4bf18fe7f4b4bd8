"""The first velocity from the first two clouds (models/priors/start.py): exact posterior draws."""

from __future__ import annotations

import numpy as np
import pytest

from artrack.core.humans import default_human
from artrack.errors import ArgumentError
from artrack.priors import AngularPrior, ConstantVelocityPrior
from artrack.priors.state.dynamics import root_dofs
from artrack.priors.state.mixture import MixturePrior
from artrack.priors.state.start import TRIM, cloud_step, start_velocity, velocity_model

HUMAN = default_human()
ROOT = root_dofs(HUMAN)  # Tx, Ty, Tz, Ry of the root
NAMES = [HUMAN.dof_names[i].rsplit(".", 1)[-1] for i in ROOT]


def _cv(spread=0.02):
    return ConstantVelocityPrior(AngularPrior(HUMAN, np.full(HUMAN.n_dof, 1e-4)), ROOT, 0.9, spread, 0.003)


def _cloud(n=400, seed=0):
    return np.random.default_rng(seed).normal([0.0, 1.0, 3.0], [0.2, 0.5, 0.1], (n, 3))


def test_a_shifted_cloud_gives_the_shift_and_the_trimmed_sampling_variance():
    z0 = _cloud()
    shift = np.array([0.08, -0.01, 0.03])
    d, r2 = cloud_step(z0, z0 + shift)
    np.testing.assert_allclose(d, shift, atol=1e-12)
    lo, hi = np.quantile(z0, [TRIM, 1 - TRIM], axis=0)
    kept = [z0[(z0[:, a] >= lo[a]) & (z0[:, a] <= hi[a]), a] for a in range(3)]
    np.testing.assert_allclose(r2, [2 * k.var() / len(z0) for k in kept], rtol=1e-12)


def test_stray_points_barely_move_the_trimmed_displacement():
    z0 = _cloud(1000)
    z1 = z0 + [0.05, 0.0, 0.0]
    z1[:20] = [9.0, 9.0, 9.0]  # 2 % of the points far away
    d, _ = cloud_step(z0, z1)
    assert abs(d[0] - 0.05) < 0.01 and abs(d[2]) < 0.01


def test_too_few_points_measure_nothing():
    assert cloud_step(_cloud(5), _cloud(400)) is None
    assert cloud_step(np.zeros((0, 3)), _cloud(400)) is None


def test_the_horizontal_root_velocities_are_posterior_draws_and_the_rest_is_kept():
    prior = _cv(spread=0.02)
    state = prior.init_state(np.repeat(HUMAN.zero_pose()[None], 64, axis=0), np.random.default_rng(3))
    z0 = _cloud()
    z1 = z0 + [0.08, 0.02, -0.03]
    d, r2 = cloud_step(z0, z1)
    got = start_velocity(prior, state, z0, z1)
    for j, name in enumerate(NAMES):
        if name in ("Tx", "Tz"):
            a = "xyz".index(name[1].lower())
            g = 0.02 ** 2 / (0.02 ** 2 + r2[a])
            np.testing.assert_allclose(got[:, j], g * d[a] + np.sqrt(1 - g) * state[:, j], rtol=0, atol=1e-15)
            assert 0.5 < g < 1.0  # 400 points: the displacement is known to about a centimetre
        else:  # the height and the heading keep the library's draw
            np.testing.assert_array_equal(got[:, j], state[:, j])


def test_a_noisy_measurement_moves_the_velocities_less():
    z0, z1 = _cloud(400), _cloud(400, seed=1) + [0.08, 0.0, 0.0]
    few = _cloud(12, seed=2), _cloud(12, seed=3) + [0.08, 0.0, 0.0]
    prior = _cv(spread=0.01)
    state = np.zeros((4, prior.state_dim))
    many = start_velocity(prior, state, z0, z1)[:, NAMES.index("Tx")]
    sparse = start_velocity(prior, state, *few)[:, NAMES.index("Tx")]
    assert np.all(np.abs(sparse) < np.abs(many))


def test_a_mixture_starts_each_particle_by_its_components_model():
    slow, fast = _cv(spread=0.001), _cv(spread=0.05)
    mix = MixturePrior([slow, fast], switching=0.0)
    state = mix.init_state(np.repeat(HUMAN.zero_pose()[None], 10, axis=0), np.random.default_rng(0))
    z0 = _cloud()
    z1 = z0 + [0.06, 0.0, 0.0]
    got = start_velocity(mix, state, z0, z1)
    labels = mix.labels(state)
    np.testing.assert_array_equal(mix.labels(got), labels)
    for k, prior in enumerate((slow, fast)):
        idx = labels == k
        np.testing.assert_allclose(got[idx, :-1], start_velocity(prior, state[idx, :-1], z0, z1), atol=1e-15)


def test_a_first_order_prior_has_nothing_to_start():
    p = AngularPrior(HUMAN, np.full(HUMAN.n_dof, 1e-4))
    assert velocity_model(p) is None
    assert start_velocity(p, None, _cloud(), _cloud()) is None
    with pytest.raises(ArgumentError):
        start_velocity(_cv(), np.zeros(4), _cloud(), _cloud())
