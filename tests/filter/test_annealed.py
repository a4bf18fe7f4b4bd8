"""The annealed layers of the particle filter (filter/annealed.py) on small controlled models."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack.core.humans import default_human
from artrack.errors import ArgumentError
from artrack.filter import Tracker
from artrack.filter.annealed import AnnealSettings, anneal_layers
from artrack.filter.resampling import effective_sample_size
from artrack.search.annealing import _weights_for_ess, beta_for_ess
from artrack.priors import AngularPrior, ConstantVelocityPrior

HUMAN = default_human()
POINTS = np.zeros((5, 3))


class PoseLikelihood:
    """log p = −|θ − target|² / (2σ²); the points only say 'evidence'."""

    def __init__(self, target, sigma=0.05):
        self.target, self.sigma = np.asarray(target, float), sigma
        self.calls = 0

    def log_likelihood(self, theta, points):
        self.calls += 1
        return -np.sum((theta - self.target) ** 2, axis=1) / (2 * self.sigma ** 2)


class TaggedPrior:
    """A first-order walk whose state is a copy of each particle's first DoF, moved with it: the state must
    stay equal to the pose through every resampling and diffusion."""

    skeleton = HUMAN

    def __init__(self, s=0.05):
        self.s = s

    def init_state(self, particles, rng):
        return particles[:, :1].copy()

    def sample_state(self, theta_prev, state, rng):
        th = theta_prev + self.s * rng.standard_normal(theta_prev.shape)
        th[:, 0] = theta_prev[:, 0] + self.s * rng.standard_normal(len(th))
        return th, th[:, :1].copy()

    def sample(self, theta_prev, rng):
        return self.sample_state(theta_prev, theta_prev[:, :1], rng)[0]

    def diffuse(self, theta, state, scale, rng):
        th = theta.copy()
        th[:, 0] += scale * self.s * rng.standard_normal(len(th))
        return th, th[:, :1].copy()


def _prior(std=0.01):
    return AngularPrior(HUMAN, np.full(HUMAN.n_dof, std ** 2))


def test_beta_for_ess_reproduces_the_start_search_weights():
    rng = np.random.default_rng(3)
    for _ in range(20):
        ll = -50 * rng.random(200) ** 2
        assert np.array_equal(_weights_for_ess(ll, 0.5), beta_for_ess(ll, 0.5)[1])


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(20, 300), spread=st.floats(5.0, 5000.0),
       alpha=st.floats(0.1, 0.9))
def test_the_betas_give_the_target_ess(seed, n, spread, alpha):
    rng = np.random.default_rng(seed)
    ll = -spread * rng.random(n)
    ll[rng.integers(n)] = -np.inf  # a hopeless particle neither counts nor breaks the bisection
    beta, w = beta_for_ess(ll, alpha, max_beta=1.0)
    np.testing.assert_allclose(w.sum(), 1.0)
    assert w[~np.isfinite(ll)].sum() == 0.0
    ess = effective_sample_size(w)
    if beta == 1.0:  # the full likelihood already keeps α N: used as it is
        assert ess >= alpha * n
    else:
        assert beta < 1.0 and abs(ess - alpha * n) <= 1e-3 * alpha * n + 1e-6


def test_a_flat_likelihood_is_not_sharpened():
    beta, w = beta_for_ess(np.zeros(50), 0.5, max_beta=1.0)
    assert beta == 1.0 and np.allclose(w, 1 / 50)


def test_one_layer_is_the_plain_filter_bit_for_bit():
    target = HUMAN.clip(HUMAN.zero_pose() + 0.05)
    runs = []
    for kw in ({}, {"layers": 1}):
        lik = PoseLikelihood(target)
        t = Tracker(HUMAN, _prior(), lik, 40, np.random.default_rng(7), **kw)
        est = [t.step(POINTS) for _ in range(5)]
        runs.append((np.array([e.theta for e in est]), t.particles.copy(), t.rng.random(), lik.calls,
                     [e.betas for e in est]))
    a, b = runs
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and a[2] == b[2] and a[3] == b[3] == 10
    assert a[4] == b[4] == [()] * 5


def test_k_layers_cost_k_likelihood_evaluations_and_report_their_betas():
    lik = PoseLikelihood(HUMAN.clip(HUMAN.zero_pose() + 0.05))
    t = Tracker(HUMAN, _prior(), lik, 40, np.random.default_rng(0), layers=3)
    e = t.step(POINTS)
    assert lik.calls == 3 + 1  # three layers, and the estimate's own likelihood
    assert len(e.betas) == 2 and all(0 < b <= 1 for b in e.betas)
    t.step(None)  # a frame without points: no layers
    assert lik.calls == 4


def test_the_intermediate_layer_keeps_the_target_share():
    """The layer resamples by exp(β ℓ) with the ESS of those weights = α N (recomputed here)."""
    rng = np.random.default_rng(1)
    particles = HUMAN.clip(HUMAN.zero_pose() + 0.2 * rng.standard_normal((100, HUMAN.n_dof)))
    lik = PoseLikelihood(HUMAN.zero_pose(), sigma=0.05)
    ll = lik.log_likelihood(particles, POINTS)
    _, _, lw, betas = anneal_layers(_prior(), lik, particles, None, np.full(100, -np.log(100)), POINTS,
                                    np.random.default_rng(2), AnnealSettings(2, alpha=0.3))
    w = np.exp(betas[0] * (ll - ll.max()))
    assert abs(effective_sample_size(w / w.sum()) - 30) < 0.05
    np.testing.assert_array_equal(lw, np.full(100, -np.log(100)))


def test_state_travels_with_its_particle_through_every_layer():
    lik = PoseLikelihood(HUMAN.clip(HUMAN.zero_pose() + 0.3), sigma=0.1)
    t = Tracker(HUMAN, TaggedPrior(), lik, 64, np.random.default_rng(5), layers=4)
    for _ in range(6):
        t.step(POINTS)
        assert np.array_equal(t.state[:, 0], t.particles[:, 0])
        assert len(np.unique(t.particles[:, 0])) > 1  # resampled and diffused, not collapsed


def test_velocity_travels_with_its_particle():
    """A constant-velocity prior: after the layers every particle's velocity is its own ancestor's (plus the
    diffusion's step), so a particle keeps the velocity of the line it descends from."""
    base = _prior(1e-4)
    dofs = np.array([HUMAN.dof_index("pelvis.Tx")])
    prior = ConstantVelocityPrior(base, dofs, damping=1.0, spread=0.05, noise=0.0)
    lik = PoseLikelihood(HUMAN.zero_pose(), sigma=0.05)
    t = Tracker(HUMAN, prior, lik, 200, np.random.default_rng(4), layers=2)
    v0 = t.state.copy()
    t.step(POINTS)
    # no velocity noise: every velocity after the frame is one of the initial ones, and the selected
    # ones are those whose step stays near the target (the target does not move)
    assert np.all(np.isin(t.state[:, 0], v0[:, 0]))
    assert np.abs(t.state).mean() < np.abs(v0).mean()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_two_layers_follow_a_target_too_fast_for_the_prior(seed):
    """The target moves 0.03 rad a frame on every non-root DoF, three times the prior's std: two layers
    (the same N) stay closer than one, seed by seed."""
    err = {}
    for layers in (1, 2):
        lik = PoseLikelihood(HUMAN.zero_pose(), sigma=0.02)
        t = Tracker(HUMAN, _prior(0.01), lik, 100, np.random.default_rng(seed), layers=layers)
        move = np.where(np.asarray(HUMAN.dof_kind) == 1, 0.0, 0.03)
        e = []
        for k in range(1, 9):
            lik.target = HUMAN.clip(HUMAN.zero_pose() + k * move)
            e.append(np.abs(t.step(POINTS).theta - lik.target).mean())
        err[layers] = float(np.mean(e))
    assert err[2] < err[1]


def test_bad_settings_are_argument_errors():
    for kw in ({"layers": 0}, {"layers": 1.5}, {"anneal_alpha": 1.0}, {"anneal_shrink": 0.0}):
        with pytest.raises(ArgumentError):
            Tracker(HUMAN, _prior(), PoseLikelihood(HUMAN.zero_pose()), 10, np.random.default_rng(0), **kw)


def test_a_partitioned_layer_moves_only_its_dofs_and_their_velocities():
    from artrack.filter.annealed import body_partitions
    from artrack.priors.state.dynamics import root_dofs

    parts = body_partitions(HUMAN)
    assert np.array_equal(np.sort(np.concatenate(parts)), np.arange(HUMAN.n_dof))
    assert set(root_dofs(HUMAN).tolist()) <= set(parts[0].tolist())
    legs = {HUMAN.dof_names[i].rsplit(".", 1)[0] for i in parts[0]}
    assert legs == {"pelvis", "l_hip", "l_knee", "r_hip", "r_knee"}
    # the velocity is on the root (in partition 0) and on one arm DoF (in partition 1)
    arm = int(np.flatnonzero([n.startswith("l_shoulder") for n in HUMAN.dof_names])[0])
    dofs = np.r_[root_dofs(HUMAN), arm]
    prior = ConstantVelocityPrior(AngularPrior(HUMAN, np.full(HUMAN.n_dof, 1e-3)), dofs, 0.9, 0.01, 0.01)
    rng = np.random.default_rng(0)
    th = np.repeat(HUMAN.zero_pose()[None], 40, axis=0)
    state = prior.init_state(th, rng)
    like = PoseLikelihood(HUMAN.zero_pose(), sigma=0.5)
    out, st, _, betas = anneal_layers(prior, like, th, state, np.full(40, -np.log(40)), POINTS, rng,
                                      AnnealSettings(2), partitions=parts)
    assert len(betas) == 1
    outside = parts[1]
    # layer 1 moved partition 0 only: the others are the resampled particles' own (all equal here)
    np.testing.assert_array_equal(out[:, outside], th[:, outside])
    assert np.all(np.std(out[:, parts[0]], axis=0) > 0)
    # the arm's velocity is a resampled copy of the input velocities, the root's were diffused
    assert set(np.round(st[:, -1], 12)) <= set(np.round(state[:, -1], 12))
    assert not set(np.round(st[:, 0], 12)) <= set(np.round(state[:, 0], 12))
