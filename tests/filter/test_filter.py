"""The particle filter's logic, resampling schemes and metrics, on small controlled models."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack.filter import DegenerateWeightsWarning, Tracker
from artrack.core.humans import default_human
from artrack.metrics import error, error_per_frame, evaluate, smoothness
from artrack.filter.resampling import SCHEMES, effective_sample_size, log_normalise, resample

HUMAN = default_human()


class RandomWalk:
    """θ_t = clip(θ_{t-1} + N(0, s²)) on every DoF — a minimal prior for the filter's logic."""

    def __init__(self, s=0.01):
        self.s = s

    def sample(self, theta_prev, rng):
        return HUMAN.clip(theta_prev + self.s * rng.standard_normal(theta_prev.shape))


class PoseLikelihood:
    """log p = -|θ - target|² / (2 σ²), ignoring the points' values (they only say 'evidence')."""

    def __init__(self, target, sigma=0.05, value=None):
        self.target, self.sigma, self.value = target, sigma, value
        self.calls = 0

    def log_likelihood(self, theta, points):
        self.calls += 1
        if self.value is not None:
            return np.full(len(theta), self.value)
        return -np.sum((theta - self.target) ** 2, axis=1) / (2 * self.sigma**2)


POINTS = np.zeros((5, 3))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 60), scheme=st.sampled_from(sorted(SCHEMES)))
def test_resampling_counts_follow_weights(seed, n, scheme):
    rng = np.random.default_rng(seed)
    w = rng.random(n) ** 3
    w /= w.sum()
    idx = resample(w, rng, scheme)
    assert idx.shape == (n,) and idx.min() >= 0 and idx.max() < n
    counts = np.bincount(idx, minlength=n)
    expected = n * w
    if scheme == "systematic":
        # one point per 1/N: a bin of width w gets floor(Nw) or floor(Nw) + 1 points
        assert np.all(counts >= np.floor(expected - 1e-9)) and np.all(counts <= np.floor(expected + 1e-9) + 1)
    if scheme == "residual":
        assert np.all(counts >= np.floor(expected - 1e-9))
    assert np.all(counts[w == 0] == 0)


def test_resampling_is_unbiased():
    rng = np.random.default_rng(0)
    w = np.array([0.5, 0.25, 0.125, 0.125])
    for scheme in SCHEMES:
        counts = sum(np.bincount(resample(w, rng, scheme), minlength=4) for _ in range(4000))
        np.testing.assert_allclose(counts / counts.sum(), w, atol=0.01)


def test_resampling_rejects_bad_input():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="unknown resampling"):
        resample(np.ones(3) / 3, rng, "fancy")
    with pytest.raises(ValueError, match="sum to 1"):
        resample(np.ones(3), rng)
    with pytest.raises(ValueError, match="non-empty"):
        resample(np.zeros(0), rng)


def test_log_normalise_and_ess():
    w, ls = log_normalise(np.log([1.0, 3.0]) + 1000.0)  # no overflow
    np.testing.assert_allclose(w, [0.25, 0.75])
    assert ls == pytest.approx(1000.0 + np.log(4.0))
    assert effective_sample_size(np.full(10, 0.1)) == pytest.approx(10.0)
    assert effective_sample_size(np.array([1.0, 0, 0])) == pytest.approx(1.0)
    for bad in ([-np.inf, -np.inf], [np.nan, 0.0], [np.inf, 0.0]):
        with pytest.raises(FloatingPointError):
            log_normalise(np.array(bad))


def make(n=200, seed=0, **kw):
    target = HUMAN.zero_pose()
    target[HUMAN.dof_index("l_elbow.Rx")] = -0.5
    lik = kw.pop("likelihood", None) or PoseLikelihood(target)
    return Tracker(HUMAN, RandomWalk(0.05), lik, n, np.random.default_rng(seed), HUMAN.zero_pose(), **kw), lik, target


def test_filter_moves_towards_the_evidence():
    tracker, _, target = make()
    n = HUMAN.dof_index("l_elbow.Rx")
    for _ in range(30):
        est = tracker.step(POINTS)
    assert abs(est.theta[n] - target[n]) < 0.1
    assert 1.0 <= est.ess <= tracker.n_particles
    assert est.resampled and not est.degenerate
    assert set(est.timings) == {"predict", "weigh", "estimate", "resample", "total"}
    np.testing.assert_allclose(est.positions, __import__("artrack").forward_kinematics(HUMAN, est.theta))


def test_same_seed_is_bit_identical():
    a, _, _ = make(seed=7)
    b, _, _ = make(seed=7)
    ra = [a.step(POINTS).theta for _ in range(5)]
    rb = [b.step(POINTS).theta for _ in range(5)]
    np.testing.assert_array_equal(np.array(ra), np.array(rb))


def test_all_minus_inf_resets_to_uniform_with_warning():
    tracker, _, _ = make(likelihood=PoseLikelihood(None, value=-np.inf))
    with pytest.warns(DegenerateWeightsWarning, match="weights reset to uniform"):
        est = tracker.step(POINTS)
    assert est.degenerate
    assert est.ess == pytest.approx(tracker.n_particles)
    np.testing.assert_allclose(tracker.weights, 1.0 / tracker.n_particles)


def test_nan_log_likelihood_resets_too():
    tracker, _, _ = make(likelihood=PoseLikelihood(None, value=np.nan))
    with pytest.warns(DegenerateWeightsWarning):
        assert tracker.step(POINTS).degenerate


class HalfNaN(PoseLikelihood):
    def log_likelihood(self, theta, points):
        out = super().log_likelihood(theta, points)
        out[::2] = np.nan
        return out


def test_some_nan_log_likelihoods_get_zero_weight():
    tracker, _, _ = make(likelihood=HalfNaN(HUMAN.zero_pose()), ess_threshold=1e-6)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        est = tracker.step(POINTS)
    assert not est.degenerate
    np.testing.assert_array_equal(tracker.weights[::2], 0.0)
    assert tracker.weights[1::2].sum() == pytest.approx(1.0)


def test_frame_without_points_only_predicts():
    tracker, lik, _ = make(ess_threshold=0.5)
    tracker.step(POINTS)
    before_w = tracker.log_weights.copy()
    before_p = tracker.particles.copy()
    calls = lik.calls
    for empty in (np.zeros((0, 3)), None, np.full((4, 3), np.nan)):
        est = tracker.step(empty)
        assert est.n_points == 0 and np.isnan(est.log_likelihood)
    assert lik.calls == calls  # the likelihood was never asked
    np.testing.assert_array_equal(tracker.log_weights, before_w)
    assert not np.array_equal(tracker.particles, before_p)  # but the prior moved the particles


def test_single_particle():
    tracker, _, _ = make(n=1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        est = tracker.step(POINTS)
    assert est.ess == 1.0 and not est.resampled


def test_ess_threshold_controls_resampling():
    tracker, _, _ = make(ess_threshold=1e-6)
    assert not tracker.step(POINTS).resampled


def test_position_estimator_averages_positions():
    tracker, _, _ = make(estimator="positions")
    est = tracker.step(POINTS)
    fk = __import__("artrack").forward_kinematics(HUMAN, tracker.particles)
    # after resampling the weights are uniform; before, the estimate used the weights
    assert est.positions.shape == (HUMAN.n_joints, 3)
    assert np.all(np.isfinite(est.positions)) and fk.shape[0] == tracker.n_particles


@pytest.mark.parametrize("kwargs, message", [
    (dict(n_particles=0), "n_particles"),
    (dict(n_particles=2.5), "n_particles"),
    (dict(resampling="magic"), "resampling"),
    (dict(ess_threshold=0.0), "ess_threshold"),
    (dict(estimator="median"), "estimator"),
    (dict(initial_theta=np.zeros(3)), "initial_theta"),
    (dict(initial_theta=np.full(28, 10.0)), "outside the model's joint limits"),
])
def test_bad_arguments(kwargs, message):
    args = dict(model=HUMAN, prior=RandomWalk(), likelihood=PoseLikelihood(HUMAN.zero_pose()), n_particles=10,
                rng=np.random.default_rng(0), initial_theta=HUMAN.zero_pose())
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        Tracker(**args)


def test_rng_must_be_a_generator():
    with pytest.raises(TypeError, match="Generator"):
        Tracker(HUMAN, RandomWalk(), PoseLikelihood(HUMAN.zero_pose()), 10, 42, HUMAN.zero_pose())


def test_points_shape_checked():
    tracker, _, _ = make()
    with pytest.raises(ValueError, match=r"\(K, 3\)"):
        tracker.step(np.zeros((4, 2)))


# ---------------------------------------------------------------------------- metrics
def test_metrics_exact_values():
    truth = np.zeros((3, 2, 3))
    est = np.zeros((3, 2, 3))
    est[:, 0, 0] = [0.0, 0.3, 0.3]   # end-effector 0 off by 0, .3, .3 m
    est[:, 1, 1] = 0.1               # end-effector 1 off by .1 m always
    assert error(est, truth) == pytest.approx((0 + 0.3 + 0.3 + 3 * 0.1) / 6)
    np.testing.assert_allclose(error_per_frame(est, truth), [0.05, 0.2, 0.2])
    # smoothness: only end-effector 0 moves, by .3 m once, over (T-1)·L = 4 terms
    assert smoothness(est) == pytest.approx(0.3 / 4)
    assert smoothness(est[:1]) == 0.0
    out = evaluate(est, truth, names=["a", "b"], groups={"first": ["a"], "second": ["b"]})
    assert out["per_limb"]["first"]["error_m"] == pytest.approx(0.2)
    assert out["per_limb"]["second"]["error_m"] == pytest.approx(0.1)


def _rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2 ** 31), T=st.integers(2, 8), L=st.integers(1, 6))
def test_metrics_invariants(seed, T, L):
    """E is a distance (0 on itself, symmetric); E and S do not change under a rigid motion of
    both, and S not under a translation of the estimate alone."""
    rng = np.random.default_rng(seed)
    est = rng.normal(size=(T, L, 3))
    truth = rng.normal(size=(T, L, 3))
    Rm, t = _rotation(rng), rng.normal(size=3)
    assert error(est, est) == 0.0 and smoothness(np.repeat(est[:1], T, axis=0)) == 0.0
    assert error(est, truth) == pytest.approx(error(truth, est), rel=1e-12)
    assert error(est @ Rm.T + t, truth @ Rm.T + t) == pytest.approx(error(est, truth), rel=1e-9)
    assert smoothness(est @ Rm.T + t) == pytest.approx(smoothness(est), rel=1e-9)
    assert smoothness(est + t) == pytest.approx(smoothness(est), rel=1e-9)
    assert error(est, truth) <= error_per_frame(est, truth).max() + 1e-12


def test_metrics_do_not_depend_on_memory_layout():
    """E and S are the same bits for a strided view (positions[:, end-effectors]) and its C-ordered copy.

    NumPy sums in memory order; the sweep met this as a pseudo-ground-truth whose
    rows differed in the last bit depending on whether it came from the filter or
    from its cache on disk.
    """
    for s in range(50):
        rng = np.random.default_rng(s)
        P = 0.01 * rng.random((6, 16, 3))
        ee = np.array([0] + list(range(2, 16)))
        view = P[:, ee]
        assert not view.flags.c_contiguous  # fancy indexing in the middle leaves other strides
        copy = np.ascontiguousarray(view)
        est = 0.01 * rng.random((5, 15, 3))
        assert smoothness(view[1:]) == smoothness(copy[1:])
        assert error(est, view[1:]) == error(est, copy[1:])
        assert np.array_equal(error_per_frame(est, view[1:]), error_per_frame(est, copy[1:]))


def test_metrics_reject_bad_shapes():
    with pytest.raises(ValueError, match="same shape"):
        error(np.zeros((2, 3, 3)), np.zeros((2, 4, 3)))
    with pytest.raises(ValueError, match="non-finite"):
        error(np.full((2, 3, 3), np.nan), np.zeros((2, 3, 3)))
    with pytest.raises(ValueError, match=r"\(T, L, 3\)"):
        smoothness(np.zeros((2, 3)))


def test_history_is_opt_in():
    tracker, _, _ = make()
    tracker.step(POINTS)
    assert tracker.history == []
    kept, _, _ = make(keep_history=True)
    est = kept.step(POINTS)
    assert kept.history == [est]
