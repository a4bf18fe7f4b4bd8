"""The compiled truncated-normal draws equal the NumPy reference bit for bit (issue 32's per-frame cost)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import special

from artrack.core.humans import default_human
from artrack.priors import angular
from artrack.priors._truncnorm_numba import (NDTR_ONE_ABOVE, NDTR_ZERO_BELOW, TAIL_BELOW, TAIL_BOUND, U_MIN,
                                             ndtr, ndtri)
from artrack.priors.angular import truncated_normal, truncated_normal_reference

MODEL = default_human()
INF = np.inf


def both(mu, sd, lo, hi, seed):
    """(kernel draw, reference draw), each from a fresh Generator(seed); also checks both consumed the same stream."""
    r1, r2 = np.random.default_rng(seed), np.random.default_rng(seed)
    with np.errstate(all="ignore"):
        x, y = truncated_normal(mu, sd, lo, hi, r1), truncated_normal_reference(mu, sd, lo, hi, r2)
    assert r1.random() == r2.random()
    return x, y


def assert_same(x, y):
    assert type(x) is type(y)
    assert np.shape(x) == np.shape(y) and np.asarray(x).dtype == np.asarray(y).dtype
    assert np.array_equal(x, y, equal_nan=True)
    # array_equal treats -0.0 == 0.0: compare the signs too. A NaN's sign bit is not a result (NumPy's own SIMD
    # and scalar loops propagate different NaN operands; NaN comes only from NaN input), so NaNs are only NaNs.
    keep = ~np.isnan(x)
    assert np.array_equal(np.signbit(x)[keep], np.signbit(y)[keep])


@pytest.fixture
def kernel_only(monkeypatch):
    """Fail if truncated_normal falls back to the reference, so the kernel path is what is compared."""
    ref = angular.truncated_normal_reference

    def refuse(*args):
        raise AssertionError("fell back to the reference")

    monkeypatch.setattr(angular, "truncated_normal_reference", refuse)
    return ref


# ------------------------------------------------------------------ scipy's functions, by address
def test_ndtr_and_ndtri_equal_scipy_bit_for_bit():
    rng = np.random.default_rng(0)
    specials = [INF, -INF, np.nan, 0.0, -0.0, 5e-324, -5e-324, 1e-300, 1e308, -1e308, 0.5, 1.0, -1.0]
    xs = np.concatenate([rng.normal(0, s, 20000) for s in (0.1, 1, 3, 10, 40)]
                        + [np.linspace(-45, 45, 20001), specials])
    got = np.array([ndtr(v) for v in xs])
    assert np.array_equal(got, special.ndtr(xs), equal_nan=True)
    ps = np.concatenate([rng.random(20000), rng.random(20000) ** 20, 10 ** -rng.uniform(0, 308, 20000),
                         1 - rng.random(20000) * 1e-10,
                         [0.0, -0.0, 1.0, 0.5, 1e-300, 5e-324, np.nan, -0.1, 1.1, INF, -INF,
                          np.nextafter(1.0, 0.0), np.nextafter(0.5, 1.0), np.nextafter(0.5, 0.0)]])
    with np.errstate(all="ignore"):
        want = special.ndtri(ps)
    got = np.array([ndtri(v) for v in ps])
    assert np.array_equal(got, want, equal_nan=True)


def test_ndtr_shortcut_thresholds_are_exact_in_scipy():
    hi = np.concatenate([np.linspace(NDTR_ONE_ABOVE, 60.0, 200001), np.logspace(np.log10(NDTR_ONE_ABOVE), 308, 3000),
                         [NDTR_ONE_ABOVE, np.nextafter(NDTR_ONE_ABOVE, INF), np.finfo(float).max, INF]])
    assert np.all(special.ndtr(hi) == 1.0)
    lo = -hi + (NDTR_ONE_ABOVE + NDTR_ZERO_BELOW)
    lo = np.concatenate([lo[lo <= NDTR_ZERO_BELOW], -np.logspace(np.log10(-NDTR_ZERO_BELOW), 308, 3000),
                         [NDTR_ZERO_BELOW, np.nextafter(NDTR_ZERO_BELOW, -INF), -np.finfo(float).max, -INF]])
    assert np.all(special.ndtr(lo) == 0.0)
    # and the shortcut is not vacuous: just inside, scipy's value is not yet 0 or 1 ... for the lower side
    assert special.ndtr(-37.5) > 0.0


def test_tail_bound_holds_in_scipy():
    """Φ(x) ∈ [0, TAIL_BOUND) for x ≤ TAIL_BELOW: too small to change 1 - Φ or u + Φ for u ≥ U_MIN."""
    x = np.concatenate([np.linspace(NDTR_ZERO_BELOW - 1.0, TAIL_BELOW, 400001),
                        [TAIL_BELOW, np.nextafter(TAIL_BELOW, -INF), -INF]])
    v = special.ndtr(x)
    assert np.all((v >= 0.0) & (v < TAIL_BOUND))
    assert 1.0 - TAIL_BOUND == 1.0
    for u in (U_MIN, 0.5, np.nextafter(1.0, 0.0), np.nextafter(U_MIN, 1.0)):
        assert u + TAIL_BOUND == u and u + v.max() == u


class FixedUniforms:
    """Stands in for the Generator: ``random(shape)`` returns chosen uniforms (both forms only call this)."""

    def __init__(self, u):
        self.u = np.asarray(u, dtype=np.float64)

    def random(self, shape):
        assert shape == self.u.shape
        return self.u.copy()


def test_kernel_equals_reference_at_chosen_uniforms(kernel_only):
    """Uniforms at and around U_MIN, 1/2 and 1 - U_MIN, with a, b at and around the tail thresholds."""
    us = np.array([0.0, 2.0 ** -53, np.nextafter(U_MIN, 0.0), U_MIN, np.nextafter(U_MIN, 1.0), 0.25,
                   np.nextafter(0.5, 0.0), 0.5, np.nextafter(0.5, 1.0), 0.75, np.nextafter(1.0 - U_MIN, 0.0),
                   1.0 - U_MIN, np.nextafter(1.0 - U_MIN, 1.0), 1.0 - 2.0 ** -53])
    edges = [TAIL_BELOW, np.nextafter(TAIL_BELOW, 0.0), np.nextafter(TAIL_BELOW, -INF), -NDTR_ONE_ABOVE,
             np.nextafter(-NDTR_ONE_ABOVE, 0.0), NDTR_ZERO_BELOW, np.nextafter(NDTR_ZERO_BELOW, 0.0), -8.0, -1.0,
             -0.0, -INF]
    a = np.array(edges)            # standardised lower bounds (mu = 0, sd = 1)
    b = -a                         # and upper bounds, every pairing
    lo = np.repeat(a, len(edges))
    hi = np.tile(b, len(edges))
    mu = np.zeros((len(us), lo.size))
    u = np.broadcast_to(us[:, None], mu.shape)
    for sd in (1.0, np.full(lo.size, 0.5)):
        box = (lo * sd, hi * sd)
        assert_same(truncated_normal(mu, sd, *box, FixedUniforms(u)), kernel_only(mu, sd, *box, FixedUniforms(u)))


# ------------------------------------------------------------------ the draws
CASES = {
    "mu deep inside": (0.0, 0.05, -1.0, 1.0),
    "no truncation": (0.0, 1.0, -INF, INF),
    "mu at the upper bound": (1.0, 0.1, -1.0, 1.0),
    "mu at the lower bound": (-1.0, 0.1, -1.0, 1.0),
    "one-sided above": (2.9, 0.05, -INF, 3.0),
    "one-sided below": (-2.9, 0.05, -3.0, INF),
    "sd tiny": (0.3, 1e-12, -1.0, 1.0),
    "sd tiny at a bound": (1.0, 1e-12, -1.0, 1.0),
    "sd huge": (0.0, 1e6, -0.1, 0.3),
    "sd huge, one-sided": (0.0, 1e6, -INF, 0.3),
    "bounds very close": (0.5, 0.1, 0.5, np.nextafter(0.5, 1.0)),
    "bounds close, sd tiny": (0.5, 1e-17, 0.5 - 1e-16, 0.5 + 1e-16),
    "bounds equal": (0.25, 0.1, 0.25, 0.25),
    "zero bounds, mu +0": (0.0, 0.01, -INF, 0.0),
    "zero bounds, mu -0": (-0.0, 0.01, 0.0, INF),
    "far tail in the box": (0.0, 0.01, 0.395, 0.4),
    "near the shortcut thresholds": (0.0, 1.0, -38.0, 9.0),
    "sd zero": (0.2, 0.0, -1.0, 1.0),
    "mu nan": (np.nan, 0.1, -1.0, 1.0),
}


@pytest.mark.parametrize("name", list(CASES))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kernel_equals_reference_on_hard_cases(name, seed, kernel_only):
    mu, sd, lo, hi = CASES[name]
    x = truncated_normal(np.full(2001, mu), sd, lo, hi, np.random.default_rng(seed))
    with np.errstate(all="ignore"):
        y = kernel_only(np.full(2001, mu), sd, lo, hi, np.random.default_rng(seed))
    assert_same(x, y)


@pytest.mark.parametrize("seed", range(40))
def test_kernel_equals_reference_on_random_boxes(seed, kernel_only):
    """(N, D) poses against (D,) limits with a mix of widths, infinities, mu at and near the bounds, and sds."""
    rng = np.random.default_rng(1000 + seed)
    N, D = int(rng.integers(1, 60)), int(rng.integers(1, 12))
    lo = -rng.exponential(1.0, D) * rng.choice([1e-6, 1.0, 10.0], D)
    hi = rng.exponential(1.0, D) * rng.choice([1e-6, 1.0, 10.0], D)
    lo[rng.random(D) < 0.2] = -INF
    hi[rng.random(D) < 0.2] = INF
    flo, fhi = np.where(np.isfinite(lo), lo, -5.0), np.where(np.isfinite(hi), hi, 5.0)
    mu = flo + rng.random((N, D)) * (fhi - flo)
    at = rng.random((N, D))
    mu = np.where(at < 0.1, np.broadcast_to(flo, (N, D)), np.where(at > 0.9, np.broadcast_to(fhi, (N, D)), mu))
    sd = 10 ** rng.uniform(-8, 2, D)
    sd_nd = sd * rng.uniform(0.5, 2.0, (N, D))
    for s in (sd, sd_nd):
        x = truncated_normal(mu, s, lo, hi, np.random.default_rng(seed))
        y = kernel_only(mu, s, lo, hi, np.random.default_rng(seed))
        assert_same(x, y)


def test_default_human_at_its_limits(kernel_only):
    """The pipeline's call: (500, 28) poses of the default human, many at a limit (incl. the 0-rad ones)."""
    rng = np.random.default_rng(7)
    N, D = 500, MODEL.n_dof
    lo, hi = MODEL.lower, MODEL.upper
    flo, fhi = np.where(np.isfinite(lo), lo, -1.0), np.where(np.isfinite(hi), hi, 1.0)
    mu = flo + rng.random((N, D)) * (fhi - flo)
    pick = rng.random((N, D))
    mu = np.where(pick < 0.15, flo, np.where(pick > 0.85, fhi, mu))
    translation = ~np.isfinite(lo)
    sd = np.where(translation, rng.uniform(0.005, 0.03, D), rng.uniform(0.01, 0.1, D))
    for k in range(5):
        assert_same(truncated_normal(mu, sd, lo, hi, np.random.default_rng(k)),
                    kernel_only(mu, sd, lo, hi, np.random.default_rng(k)))


@pytest.mark.parametrize("shapes", [
    ((0, 5), (5,), (5,)),          # no particles
    ((3, 0), (0,), (0,)),          # no DoFs
    ((0,), (), ()),
    ((1,), (), ()),                # a single element
    ((1, 1), (1,), (1,)),
    ((7, 4), (7, 1), (4,)),        # sd per particle
    ((7, 4), (4,), (7, 4)),        # limits per particle
    ((2, 3, 4), (4,), (3, 4)),     # more axes
    ((4,), (3, 4), (4,)),          # sd broadcasts mu: the uniforms are shared across the new axis
])
def test_kernel_equals_reference_on_shapes(shapes, kernel_only):
    mu_shape, sd_shape, box_shape = shapes
    rng = np.random.default_rng(3)
    lo = -rng.random(box_shape) - 0.01
    hi = rng.random(box_shape) + 0.01
    mu = np.clip(rng.normal(0, 0.3, mu_shape), lo if lo.ndim <= len(mu_shape) else -0.01, 0.01)
    sd = rng.uniform(0.01, 0.5, sd_shape)
    assert_same(truncated_normal(mu, sd, lo, hi, np.random.default_rng(1)),
                kernel_only(mu, sd, lo, hi, np.random.default_rng(1)))


@pytest.mark.parametrize("args", [
    (0.1, 0.2, -1.0, 1.0),                                      # all scalars
    (np.zeros(6, dtype=np.float32), 0.1, -1.0, 1.0),            # float32
    (np.zeros(6, dtype=int), 1, -2, 2),                         # integers
    (np.asfortranarray(np.zeros((6, 4))), 0.1, -np.ones(4), np.ones(4)),   # Fortran order
    (np.zeros((6, 8))[:, ::2], 0.1, -1.0, 1.0),                 # strided
])
def test_other_inputs_take_the_reference(args):
    assert_same(*both(*args, seed=4))


def test_signed_zeros_at_zero_limits_match(kernel_only):
    """Ties between ±0 and a 0 limit: NumPy's clip decides them, as in the reference."""
    mu = np.array([[0.0, -0.0, 0.0, -0.0]] * 8)
    for lo, hi in [(np.array([0.0, 0.0, -0.0, -0.0]), INF), (-INF, np.array([0.0, 0.0, -0.0, -0.0])),
                   (0.0, 1.0), (-0.0, 1.0), (-1.0, 0.0), (-1.0, -0.0)]:
        for sd in (1e-300, 0.1, np.array([1e-300, 0.1, 5e-324, 1.0])):
            for seed in range(3):
                with np.errstate(all="ignore"):  # lower/upper = ±inf over a denormal sd overflows
                    assert_same(truncated_normal(mu, sd, lo, hi, np.random.default_rng(seed)),
                                kernel_only(mu, sd, lo, hi, np.random.default_rng(seed)))


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(-1e3, 1e3), st.floats(0, 1e3), st.floats(0, 1e3),
       st.floats(1e-300, 1e300), st.booleans(), st.booleans())
def test_kernel_equals_reference_property(seed, centre, below, above, sd, lower_inf, upper_inf):
    lo = -INF if lower_inf else centre - below
    hi = INF if upper_inf else centre + above
    rng = np.random.default_rng(seed)
    mu = np.clip(centre + rng.normal(0, 1, (5, 3)) * sd, lo, hi)
    x, y = both(mu, sd, lo, hi, seed)
    assert_same(x, y)
