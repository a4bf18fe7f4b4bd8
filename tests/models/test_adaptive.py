"""The adaptive prior: a library prior whose variances follow the filter's own estimates (issue 11)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack.core.humans import default_human
from artrack.core.kinematics import end_effector_positions
from artrack.errors import ArgumentError
from artrack.filter import Tracker
from artrack.priors import AngularPrior, ConstantVelocityPrior, ProjectedPrior, TangentPrior
from artrack.priors.state.adaptive import AdaptivePrior
from artrack.priors.state.dynamics import root_dofs
from artrack.priors.library.pooled import default_library

MODEL = default_human()
D, L = MODEL.n_dof, MODEL.n_end_effectors
ZERO = MODEL.clip(MODEL.zero_pose()).reshape(-1)


def _angular(v0=1e-4):
    return AngularPrior(MODEL, np.full(D, v0))


def test_posterior_mean_update_is_exact():
    # ν0 = 0.5 s / 0.05 s = 10 pseudo-frames; λ = 1 − 0.05 / 1 = 0.95
    p = AdaptivePrior(_angular(1e-4), np.full(D, 1e-4), 0.05, pseudo_count=0.5, window=1.0, lag=0.0,
                      floor=1e-3, ceiling=100.0)
    assert p.nu0 == pytest.approx(10.0) and p.forget == pytest.approx(0.95)
    j = 10  # a rotation DoF away from the root
    steps = [0.0, 0.02, 0.0]
    est = ZERO.copy()
    p.observe(est)
    np.testing.assert_array_equal(p.ratio, 1.0)  # one estimate: nothing to difference yet
    S, n = 0.0, 0.0
    for dj in steps:
        prev = est.copy()
        est = prev.copy()
        est[j] += dj
        p.observe(est)
        S, n = 0.95 * S + dj * dj, 0.95 * n + 1.0
    expect = (10 * 1e-4 + S) / (10 + n) / 1e-4
    assert p.ratio[j] == pytest.approx(expect, rel=1e-12)
    others = np.delete(np.arange(D), j)
    np.testing.assert_allclose(p.ratio[others], 10 / (10 + n), rtol=1e-12)
    np.testing.assert_allclose(p.variances, 1e-4 * p.ratio, rtol=1e-12)


def test_the_lag_divides_the_change_over_k_frames_by_k():
    p = AdaptivePrior(_angular(1e-4), np.full(D, 1e-4), 1 / 30, lag=3 / 30, floor=1e-6, ceiling=1e6)
    assert p.lag == 3
    est = [ZERO.copy() for _ in range(5)]
    for k in range(1, 5):
        est[k] = est[k - 1].copy()
        est[k][10] += 0.01 * (-1) ** k  # jitter: back and forth
        est[k][12] += 0.02  # a steady motion
    for e in est[:3]:
        p.observe(e)
    assert p.observed == 0  # three estimates: no change over three frames yet
    p.observe(est[3])
    assert p.observed == 1
    nu0 = 10.0
    d = p.change(est[0], est[3]) / 9
    assert d[12] == pytest.approx(0.02 ** 2) and d[10] == pytest.approx(0.01 ** 2 / 9)
    np.testing.assert_allclose(p.ratio, (nu0 * 1e-4 + d) / (nu0 + 1) / 1e-4, rtol=1e-12)


def test_spatial_groups_are_end_effectors_and_use_the_change_of_the_points():
    base = TangentPrior(MODEL, np.full(3 * L, 4e-6))
    p = AdaptivePrior(base, np.full(3 * L, 4e-6), 1 / 30, lag=0.0, floor=1e-6, ceiling=1e6)
    assert p.n_groups == L
    a = ZERO.copy()
    b = a.copy()
    b[12] += 0.05
    F = end_effector_positions(MODEL, np.stack([a, b]))
    np.testing.assert_allclose(p.change(a, b), np.sum((F[1] - F[0]) ** 2, axis=-1), rtol=1e-12)
    p.observe(a)
    p.observe(b)
    nu0 = (1 / 3) * 30
    np.testing.assert_allclose(p.ratio, (nu0 * 12e-6 + p.change(a, b)) / (nu0 + 1) / 12e-6, rtol=1e-12)
    # one factor for the three coordinates of a point
    np.testing.assert_allclose(p.variances.reshape(L, 3), 4e-6 * np.repeat(p.ratio[:, None], 3, axis=1), rtol=1e-12)


def test_velocity_dofs_are_left_to_the_dynamics():
    cv = ConstantVelocityPrior(_angular(1e-4), root_dofs(MODEL), 0.9, 0.01, 0.001)
    p = AdaptivePrior(cv, np.full(D, 1e-4), 1 / 30)
    C = root_dofs(MODEL)
    a = ZERO.copy()
    b = a.copy()
    b[C] += 0.3  # the root walks and turns: no change of the pose left for the base prior
    np.testing.assert_array_equal(p.change(a, b), 0.0)
    for _ in range(5):
        p.observe(a)
        a = a.copy()
        a[C] += 0.3
    np.testing.assert_array_equal(p.ratio[C], 1.0)
    assert np.all(p.ratio[np.setdiff1d(np.arange(D), C)] < 1.0)
    assert p.inner.base is p._base  # the dynamics move by the adapted base


def test_bounds_still_subject_and_wild_jitter():
    p = AdaptivePrior(_angular(1e-4), np.full(D, 1e-4), 1 / 30, lag=0.0)
    for _ in range(400):  # nothing moves: the library keeps ν0 / (ν0 + n) of the say, n -> the window W
        p.observe(ZERO)
    n = (1 - p.forget ** 399) / (1 - p.forget)
    np.testing.assert_allclose(p.ratio, p.nu0 / (p.nu0 + n), rtol=1e-9)
    p = AdaptivePrior(_angular(1e-4), np.full(D, 1e-4), 1 / 30, pseudo_count=0.01, lag=0.0)
    for _ in range(400):
        p.observe(ZERO)
    np.testing.assert_allclose(p.ratio, p.floor)
    rng = np.random.default_rng(0)
    for _ in range(400):
        p.observe(MODEL.clip(ZERO + rng.normal(0, 0.5, D)))
    np.testing.assert_allclose(p.ratio, p.ceiling)


def test_init_state_resets_and_the_first_step_is_the_wrapped_priors_draw():
    base = _angular(1e-3)
    p = AdaptivePrior(base, np.full(D, 1e-3), 1 / 30, lag=0.0)
    start = np.tile(ZERO, (30, 1))
    state = p.init_state(start, np.random.default_rng(0))
    assert state.shape == (30, 0)
    a, s2 = p.sample_state(start, state, np.random.default_rng(5))
    np.testing.assert_array_equal(a, base.sample(start, np.random.default_rng(5)))
    assert s2.shape == (30, 0)
    for _ in range(3):
        a, s2 = p.sample_state(a, s2, np.random.default_rng(1))
    assert p.observed == 3 and not np.all(p.ratio == 1)
    p.init_state(start, np.random.default_rng(0))
    assert p.observed == 0 and p.last_estimate is None
    np.testing.assert_array_equal(p.ratio, 1.0)
    np.testing.assert_array_equal(p.variances, base.variances)


def test_tracker_runs_it_and_keeps_its_statistics_to_one_track():
    from artrack.tracking.run import make_likelihood
    from artrack.tracking.clip import prepare_clip

    clip = prepare_clip(None, 6, points=300)
    prior = default_library().make_prior("projected", clip.model, adaptive=True)
    assert isinstance(prior, AdaptivePrior) and isinstance(prior.inner, ProjectedPrior)
    lik = make_likelihood(clip)
    tracks = []
    for _ in range(2):  # the second track starts afresh: the same seed gives the same track
        tr = Tracker(clip.model, prior, lik, 40, np.random.default_rng(0), clip.model.clip(clip.theta[0]))
        assert tr.state.shape == (40, 0)
        tracks.append([tr.step(pts).theta for pts in clip.points[1:6]])
        assert prior.observed == 5 - prior.lag
        assert np.all((prior.ratio >= prior.floor) & (prior.ratio <= prior.ceiling))
    np.testing.assert_array_equal(tracks[0], tracks[1])


def test_library_reference_is_the_uncalibrated_statistic():
    lib = default_library()
    for name in ("angular", "tangent"):
        for dyn in ("random-walk", "constant-velocity"):
            adapted = lib.make_prior(name, MODEL, dynamics=dyn, adaptive=True)
            raw = lib.uncalibrated().make_prior(name, MODEL, dynamics=dyn)
            plain = lib.make_prior(name, MODEL, dynamics=dyn)
            raw_base = getattr(raw, "base", raw)
            np.testing.assert_allclose(adapted.reference_full, raw_base.variances, rtol=1e-12)
            np.testing.assert_array_equal(adapted.variances, getattr(plain, "base", plain).variances)


def test_bad_arguments():
    with pytest.raises(ArgumentError):
        AdaptivePrior(_angular(), np.full(D - 1, 1e-4), 1 / 30)
    with pytest.raises(ArgumentError):
        AdaptivePrior(_angular(), np.full(D, -1.0), 1 / 30)
    with pytest.raises(ArgumentError):
        AdaptivePrior(_angular(), np.full(D, 1e-4), 0.0)
    with pytest.raises(ArgumentError):
        AdaptivePrior(_angular(), np.full(D, 1e-4), 1 / 30, floor=2.0)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.lists(st.floats(-0.3, 0.3), min_size=D, max_size=D), min_size=1, max_size=12),
       st.floats(0.01, 1.0), st.floats(0.1, 10.0), st.booleans())
def test_property_bounds_and_the_variances_it_moves_by(moves, pseudo, window, second_order):
    base = _angular(1e-4)
    prior = ConstantVelocityPrior(base, root_dofs(MODEL), 0.9, 0.01, 0.001) if second_order else base
    p = AdaptivePrior(prior, np.full(D, 1e-4), 1 / 30, pseudo_count=pseudo, window=window)
    est = ZERO.copy()
    p.observe(est)
    for m in moves:
        est = MODEL.clip(est + np.asarray(m))
        p.observe(est)
        assert np.all((p.ratio >= p.floor - 1e-15) & (p.ratio <= p.ceiling + 1e-15))
        np.testing.assert_allclose(p.variances, base.variances * p.ratio, rtol=1e-12)
        if second_order:
            np.testing.assert_array_equal(p.ratio[root_dofs(MODEL)], 1.0)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(1e-6, 1e-2), min_size=D, max_size=D), st.integers(1, 20))
def test_property_motion_as_the_library_expects_keeps_its_variances(ref, frames):
    # every observed squared change equals the reference: the posterior mean is the reference itself
    ref = np.asarray(ref)
    p = AdaptivePrior(_angular(), ref, 1 / 30, lag=0.0, floor=1e-9, ceiling=1e9)
    est = ZERO.copy()
    p.observe(est)
    for k in range(frames):  # steps of at most 0.1 (rad or m): no wrapping
        est = est + (-1) ** k * np.sqrt(ref)
        p.observe(est)
    np.testing.assert_allclose(p.ratio, 1.0, rtol=1e-9)
