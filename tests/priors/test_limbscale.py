"""Per-particle, per-limb std factors selected by the filter (issue 11's per-limb library priors)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack.core.humans import default_human
from artrack.errors import ArgumentError
from artrack.priors import AngularPrior, ConstantVelocityPrior, ProjectedPrior, TangentPrior
from artrack.priors.angular import truncated_normal
from artrack.priors.state.dynamics import root_dofs
from artrack.priors.library.pooled import default_library
from artrack.priors.state.limbscale import GROUPS, HIGH, LOW, LimbScalePrior, variance_groups
from artrack.priors.library.per_limb import PerLimbLibrary
MODEL = default_human()
D, L = MODEL.n_dof, MODEL.n_end_effectors
G = len(GROUPS)
ZERO = MODEL.clip(MODEL.zero_pose()).reshape(-1)
LIB = default_library()


def _start(n):
    return np.tile(ZERO, (n, 1))


def test_groups_of_every_variance():
    ang = variance_groups(AngularPrior(MODEL, np.full(D, 1e-3)))
    names = list(GROUPS)
    for j, n in enumerate(MODEL.dof_names):
        assert n.split(".")[0] in GROUPS[names[ang[j]]]
    sp = variance_groups(TangentPrior(MODEL, np.full(3 * L, 1e-5)))
    assert sp.shape == (3 * L,)
    for i, n in enumerate(MODEL.end_effector_names):
        assert np.all(sp[3 * i:3 * i + 3] == names.index(next(g for g in GROUPS if n in GROUPS[g])))
    with pytest.raises(ArgumentError):
        variance_groups(AngularPrior(MODEL, np.full(D, 1e-3)), {"arms": ("l_elbow",)})


@pytest.mark.parametrize("make", [lambda: AngularPrior(MODEL, np.full(D, 1e-3)),
                                  lambda: TangentPrior(MODEL, np.full(3 * L, 1e-5)),
                                  lambda: ProjectedPrior(MODEL, np.full(3 * L, 1e-5))])
def test_with_every_factor_one_the_draw_is_the_base_priors(make):
    base = make()
    p = LimbScalePrior(base, None, low=1.0, high=1.0)
    start = _start(12)
    state = p.init_state(start, np.random.default_rng(0))
    np.testing.assert_array_equal(state, 0.0)
    theta, state2 = p.sample_state(start, state, np.random.default_rng(3))
    rng = np.random.default_rng(3)
    rng.standard_normal((12, G))  # the factors' drift comes first
    np.testing.assert_array_equal(theta, base.sample(start, rng))
    np.testing.assert_array_equal(state2, 0.0)


def test_each_particle_draws_with_its_own_spread():
    base = AngularPrior(MODEL, np.full(D, 1e-4))
    p = LimbScalePrior(base, None)
    start = _start(5)
    f = np.random.default_rng(1).uniform(0.2, 2.0, (5, G))
    got = p.draw(start, f, np.random.default_rng(9))
    expect = truncated_normal(start, base.std * f[:, p.groups], MODEL.lower, MODEL.upper, np.random.default_rng(9))
    np.testing.assert_array_equal(got, expect)
    np.testing.assert_array_equal(base.std, np.full(D, 1e-2))  # the base prior is untouched


def test_the_root_velocity_moves_with_its_own_factor():
    cv = ConstantVelocityPrior(AngularPrior(MODEL, np.full(D, 1e-6)), root_dofs(MODEL), 0.5, 0.02, 0.01)
    p = LimbScalePrior(cv.base, cv, low=1.0, high=1.0, velocity_low=0.25, drift=0.0)
    C = len(root_dofs(MODEL))
    start = _start(4)
    state = p.init_state(start, np.random.default_rng(0))
    assert state.shape == (4, C + G + 1) and p.state_dim == C + G + 1
    rng = np.random.default_rng(0)
    s = rng.uniform(p.lo, p.log_high, (4, G + 1))
    v0 = rng.standard_normal((4, C)) * 0.02 * np.exp(s[:, -1:])
    np.testing.assert_array_equal(state[:, :C], v0)
    _, state2 = p.sample_state(start, state, np.random.default_rng(4))
    rng = np.random.default_rng(4)
    rng.standard_normal((4, G + 1))
    v1 = 0.5 * v0 + 0.01 * np.exp(s[:, -1:]) * rng.standard_normal((4, C))
    np.testing.assert_allclose(state2[:, :C], v1, rtol=1e-12)
    np.testing.assert_array_equal(state2[:, C:], s)  # no drift


def test_per_limb_library_uses_the_uncalibrated_library():
    lib = PerLimbLibrary(LIB)
    assert lib.source.startswith("per-limb:") and lib.n_clips == LIB.n_clips and lib.frame_time == LIB.frame_time
    for name in ("angular", "projected", "tangent"):
        for dyn in ("random-walk", "constant-velocity"):
            p = lib.make_prior(name, MODEL, dynamics=dyn)
            raw = LIB.make_prior(name, MODEL, dynamics=dyn, calibrated=False)
            assert isinstance(p, LimbScalePrior) and (p.velocity is not None) == (dyn == "constant-velocity")
            np.testing.assert_array_equal(p.base.variances, getattr(raw, "base", raw).variances)
    with pytest.raises(TypeError):
        PerLimbLibrary("default")


def test_the_filter_runs_it_and_records_the_source():
    from artrack.tracking.config import TrackConfig
    from artrack.tracking.clip import prepare_clip
    from artrack.tracking.run import run_tracking

    clip = prepare_clip(None, 4, points=200)
    res = run_tracking(clip, TrackConfig.paper(prior="tangent", particles=16), 0, library=PerLimbLibrary(LIB),
                       dynamics="constant-velocity", warm_up=False)
    assert res.metrics["prior_source"].startswith("per-limb:")
    assert np.isfinite(res.metrics["error_m"])


def test_the_prior_source_with_per_limb_spread():
    from artrack.tracking.config import TrackConfig
    from artrack.tracking.prior_source import resolve_prior_source

    _, lib, dyn = resolve_prior_source(TrackConfig(per_limb=True))
    assert isinstance(lib, PerLimbLibrary) and dyn == "constant-velocity"
    _, lib, _ = resolve_prior_source(TrackConfig(per_limb=False))
    assert not isinstance(lib, PerLimbLibrary)
    with pytest.raises(ArgumentError):
        TrackConfig(library="clip", per_limb=True)


def test_bad_arguments():
    base = AngularPrior(MODEL, np.full(D, 1e-3))
    with pytest.raises(ArgumentError):
        LimbScalePrior(base, None, low=2.0, high=1.0)
    with pytest.raises(ArgumentError):
        LimbScalePrior(ConstantVelocityPrior(base, root_dofs(MODEL), 0.5, 0.01), None)
    with pytest.raises(ArgumentError):
        LimbScalePrior(base, None, frame_time=0.0)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-30, 30), min_size=G, max_size=G), st.floats(0.01, 1.0), st.floats(1.0, 8.0))
def test_property_factors_stay_in_their_range_and_inside_is_unchanged(s, low, high):
    p = LimbScalePrior(AngularPrior(MODEL, np.full(D, 1e-3)), None, low=low, high=high)
    r = p._reflect(np.array([s]))
    assert np.all(r >= np.log(low) - 1e-9) and np.all(r <= np.log(high) + 1e-9)
    inside = np.clip(np.array([s]), np.log(low), np.log(high))
    np.testing.assert_allclose(p._reflect(inside), inside, atol=1e-9)


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2 ** 31), st.integers(1, 6))
def test_property_draws_stay_within_the_limits_and_state_keeps_its_shape(seed, steps):
    cv = LIB.make_prior("angular", MODEL, dynamics="constant-velocity")
    p = LimbScalePrior(cv.base, cv)
    rng = np.random.default_rng(seed)
    th = _start(8)
    state = p.init_state(th, rng)
    for _ in range(steps):
        th, state = p.sample_state(th, state, rng)
        assert np.all(MODEL.within_limits(th, atol=1e-9))
        f = p.factors(state)
        assert f.shape == (8, G + 1)
        assert np.all(f[:, :G] >= LOW * (1 - 1e-9)) and np.all(f <= HIGH * (1 + 1e-9))
