"""A prior's noise at a smaller scale (models/priors/diffusion.py): exact draws for every kind of prior."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack.core.humans import default_human
from artrack.errors import ArgumentError
from artrack.priors import AngularPrior, ConstantVelocityPrior, ProjectedPrior, TangentPrior
from artrack.priors.diffusion import diffuse, scaled
from artrack.priors.state.limbscale import LimbScalePrior
from artrack.priors.state.mixture import MixturePrior
HUMAN = default_human()
L3 = 3 * HUMAN.n_end_effectors


def _poses(n, seed=0):
    rng = np.random.default_rng(seed)
    return HUMAN.clip(HUMAN.zero_pose() + 0.1 * rng.standard_normal((n, HUMAN.n_dof)))


@pytest.mark.parametrize("make", [
    lambda v: AngularPrior(HUMAN, np.full(HUMAN.n_dof, v)),
    lambda v: ProjectedPrior(HUMAN, np.full(L3, v), backend="numpy"),
    lambda v: TangentPrior(HUMAN, np.full(L3, v)),
])
def test_a_first_order_prior_at_scale_s_is_the_prior_with_s_times_its_std(make):
    th = _poses(6)
    s = 0.4
    got, state = diffuse(make(1e-3), th, None, s, np.random.default_rng(1))
    want = make(1e-3 * s * s).sample(th, np.random.default_rng(1))
    assert state is None
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert np.all(HUMAN.within_limits(got, atol=1e-9))


def test_scaled_leaves_the_prior_as_it_was():
    p = AngularPrior(HUMAN, np.full(HUMAN.n_dof, 1e-3))
    q = scaled(p, 0.5)
    np.testing.assert_array_equal(p.std, np.sqrt(p.variances))
    np.testing.assert_allclose(q.std, 0.5 * p.std)
    for bad in (-1.0, 0.0, np.nan):
        with pytest.raises(ArgumentError):
            scaled(p, bad)


def test_a_small_scale_keeps_the_pose_close_and_zero_is_refused():
    th = _poses(4)
    prior = AngularPrior(HUMAN, np.full(HUMAN.n_dof, 1e-3))
    got, _ = diffuse(prior, th, None, 1e-6, np.random.default_rng(0))
    assert np.abs(got - th).max() < 1e-6
    with pytest.raises(ArgumentError, match="> 0"):
        diffuse(prior, th, None, 0.0, np.random.default_rng(0))


def test_constant_velocity_diffuses_the_velocity_and_moves_the_pose_with_it():
    base = AngularPrior(HUMAN, np.full(HUMAN.n_dof, 1e-4))
    dofs = np.array([HUMAN.dof_index("pelvis.Tx"), HUMAN.dof_index("pelvis.Tz")])
    prior = ConstantVelocityPrior(base, dofs, damping=0.9, spread=0.02, noise=[0.01, 0.03])
    th, v = _poses(5), np.random.default_rng(2).standard_normal((5, 2)) * 0.02
    s = 0.5
    got, v2 = diffuse(prior, th, v, s, np.random.default_rng(3))
    rng = np.random.default_rng(3)
    want_v = v + s * prior.noise * rng.standard_normal(v.shape)  # no damping: the frame's step was made
    centre = th.copy()
    centre[:, dofs] += want_v - v
    want = AngularPrior(HUMAN, base.variances * s * s).sample(HUMAN.clip(centre), rng)
    np.testing.assert_allclose(v2, want_v, atol=1e-15)
    np.testing.assert_allclose(got, want, atol=1e-12)
    assert v is not v2


def test_per_limb_factors_scale_with_the_layer_and_stay_in_the_state():
    base = AngularPrior(HUMAN, np.full(HUMAN.n_dof, 1e-4))
    prior = LimbScalePrior(base)
    th = _poses(8)
    state = prior.init_state(th, np.random.default_rng(0))
    got, st2 = diffuse(prior, th, state, 0.25, np.random.default_rng(4))
    want = prior.draw(th, 0.25 * prior.factors(state), np.random.default_rng(4))
    np.testing.assert_allclose(got, want, atol=1e-12)
    np.testing.assert_array_equal(st2, state)


def test_a_mixture_diffuses_each_particle_by_its_own_component():
    small = AngularPrior(HUMAN, np.full(HUMAN.n_dof, 1e-8))
    large = AngularPrior(HUMAN, np.full(HUMAN.n_dof, 1e-2))
    mix = MixturePrior([small, large])
    th = _poses(40)
    state = mix.init_state(th, np.random.default_rng(0))
    got, st2 = diffuse(mix, th, state, 1.0, np.random.default_rng(1))
    moved = np.abs(got - th).max(axis=1)
    lab = mix.labels(state)
    assert moved[lab == 0].max() < 1e-3 < moved[lab == 1].min()
    np.testing.assert_array_equal(st2, state)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), s=st.floats(0.01, 2.0))
def test_diffused_poses_stay_within_the_limits(seed, s):
    rng = np.random.default_rng(seed)
    th = HUMAN.clip(HUMAN.zero_pose() + rng.uniform(-3, 3, (10, HUMAN.n_dof)))
    for prior in (AngularPrior(HUMAN, np.full(HUMAN.n_dof, 0.05)), TangentPrior(HUMAN, np.full(L3, 1e-3))):
        got, _ = diffuse(prior, th, None, s, rng)
        assert np.all(HUMAN.within_limits(got, atol=1e-9))


def test_a_second_order_prior_it_does_not_know_is_refused():
    class Odd:
        skeleton = HUMAN

        def sample_state(self, theta, state, rng):
            return theta, state

    with pytest.raises(ArgumentError, match="diffuse"):
        diffuse(Odd(), _poses(2), np.zeros((2, 1)), 0.5, np.random.default_rng(0))
