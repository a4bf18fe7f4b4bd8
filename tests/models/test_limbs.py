"""The per-limb mixture of a library: each particle carries which limbs are still (issue 11)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack.core.humans import default_human
from artrack.errors import ArgumentError
from artrack.models.priors import ConstantVelocityPrior
from artrack.models.priors.library import default_library
from artrack.models.priors.limbs import GROUPS, STILL_FACTOR, LimbMixtureLibrary, group_scales, limb_mixture
from artrack.models.priors.mixture import MixturePrior

MODEL = default_human()
LIB = default_library()


def test_components_are_the_product_of_still_and_moving_limbs():
    for name in ("angular", "projected", "tangent"):
        mix = limb_mixture(LIB, name, MODEL)
        assert isinstance(mix, MixturePrior) and mix.n_components == 2 ** len(GROUPS)
        assert mix.names[0] == "still: none" and mix.names[-1] == "still: " + ", ".join(GROUPS)
        moving = LIB.make_prior(name, MODEL)
        np.testing.assert_array_equal(mix.components[0].variances, moving.variances)
        for k, still in enumerate(itertools.product((False, True), repeat=len(GROUPS))):
            groups = [g for g, s in zip(GROUPS, still) if s]
            expect = LIB.make_prior(name, MODEL, scale=group_scales(MODEL, name, groups) or None)
            np.testing.assert_array_equal(mix.components[k].variances, expect.variances)


def test_still_limbs_have_the_factor_on_their_own_points_only():
    mix = limb_mixture(LIB, "projected", MODEL)
    k = mix.names.index("still: left arm")
    ratio = (mix.components[k].variances / mix.components[0].variances).reshape(-1, 3)
    for i, n in enumerate(MODEL.end_effector_names):
        want = STILL_FACTOR ** 2 if n in GROUPS["left arm"] else 1.0
        np.testing.assert_allclose(ratio[i], want, rtol=1e-12)
    ang = limb_mixture(LIB, "angular", MODEL)
    k = ang.names.index("still: right arm")
    ratio = ang.components[k].variances / ang.components[0].variances
    for j, n in enumerate(MODEL.dof_names):
        want = STILL_FACTOR ** 2 if n.split(".")[0] in GROUPS["right arm"] else 1.0
        assert ratio[j] == pytest.approx(want, rel=1e-12)


def test_a_still_body_has_no_root_velocity():
    mix = limb_mixture(LIB, "angular", MODEL, dynamics="constant-velocity")
    for comp, label in zip(mix.components, mix.names):
        assert isinstance(comp, ConstantVelocityPrior)
        if "body" in label:
            assert np.all(comp.damping == 0) and np.all(comp.spread == 0) and np.all(comp.noise == 0)
        else:
            assert np.any(comp.spread > 0)
    start = np.tile(MODEL.clip(MODEL.zero_pose()), (64, 1))
    state = mix.init_state(start, np.random.default_rng(0))
    body_still = np.array(["body" in mix.names[k] for k in mix.labels(state)])
    np.testing.assert_array_equal(state[body_still, :-1], 0.0)


def test_library_wrapper_stands_for_a_library():
    limbs = LimbMixtureLibrary(LIB)
    assert limbs.source.startswith("limbs:") and limbs.n_clips == LIB.n_clips
    assert limbs.frame_time == LIB.frame_time
    p = limbs.make_prior("tangent", MODEL, dynamics="constant-velocity", frame_time=LIB.frame_time / 4)
    assert isinstance(p, MixturePrior) and p.switching == pytest.approx(limbs.switching / 4)
    assert limbs.uncalibrated().library.calibration == {}
    with pytest.raises(TypeError):
        LimbMixtureLibrary("default")
    with pytest.raises(ArgumentError):
        LimbMixtureLibrary(LIB, factor=0.0)
    with pytest.raises(ArgumentError):
        group_scales(MODEL, "angular", ["tail"])


def test_run_tracking_takes_it_and_records_the_source():
    from artrack.experiments.run import TrackConfig, prepare_clip, run_tracking

    clip = prepare_clip(None, 4, points=200)
    res = run_tracking(clip, TrackConfig(prior="angular", particles=16), 0, library=LimbMixtureLibrary(LIB),
                       dynamics="constant-velocity", warm_up=False)
    assert res.metrics["prior_source"].startswith("limbs:")
    assert np.isfinite(res.metrics["error_m"])


@settings(max_examples=25, deadline=None)
@given(st.floats(0.01, 1.0), st.sampled_from(["angular", "projected", "tangent"]),
       st.lists(st.sampled_from(list(GROUPS)), unique=True))
def test_property_still_factors_only_shrink_and_only_their_groups(factor, name, still):
    moving = LIB.make_prior(name, MODEL)
    p = LIB.make_prior(name, MODEL, scale=group_scales(MODEL, name, still, factor) or None)
    ratio = np.asarray(p.variances) / np.asarray(moving.variances)
    assert np.all(ratio <= 1 + 1e-12)
    assert np.all(ratio >= factor ** 2 * (1 - 1e-12)) or np.any(np.asarray(p.variances) <= 1e-8 * (1 + 1e-9))
    names = MODEL.end_effector_names if name != "angular" else [n.split(".")[0] for n in MODEL.dof_names]
    per = np.repeat(np.arange(len(names)), 3) if name != "angular" else np.arange(len(names))
    mine = {q for g in still for q in GROUPS[g]}
    for i, j in enumerate(per):
        if names[j] not in mine:
            assert ratio[i] == pytest.approx(1.0, rel=1e-12)
