"""A velocity on every DoF (``fit_library(velocity="all")``): learned damping per DoF, and what the prior moves."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from artrack.core.humans import default_motion
from artrack.core.motion import Motion
from artrack.errors import ArgumentError
from artrack.priors import ConstantVelocityPrior
from artrack.priors.state.dynamics import root_dofs
from artrack.priors.library.pooled import fit_library, load_library, prepare_training, save_library


@pytest.fixture(scope="module")
def training():
    a = prepare_training(default_motion(40), "a")
    m = default_motion(50)
    th = m.theta.copy()
    th[:, 0] += 2.0
    b = prepare_training(Motion(m.skeleton, th, m.frame_time), "b")
    return [a, b]


def test_every_dof_carries_a_velocity(training, tmp_path):
    lib = fit_library(training, calibrate=False, velocity="all")
    model = training[0].model
    assert lib.velocity_scope == "all" and set(lib.velocity) == set(model.dof_names)
    prior = lib.make_prior("angular", model, dynamics="constant-velocity")
    assert isinstance(prior, ConstantVelocityPrior)
    assert prior.dofs.tolist() == list(range(model.n_dof))
    path = tmp_path / "all.json"
    save_library(lib, path)
    back = load_library(path)
    assert back.velocity_dofs(model).tolist() == list(range(model.n_dof)) and back.velocity_scope == "all"


def test_root_scope_is_the_old_model(training):
    lib = fit_library(training, calibrate=False)
    model = training[0].model
    assert lib.velocity_scope == "root"
    assert lib.velocity_dofs(model).tolist() == root_dofs(model).tolist()
    assert lib.make_prior("projected", model, dynamics="constant-velocity").dofs.tolist() == root_dofs(model).tolist()
    # the root's statistics do not depend on which other DoFs get a velocity
    every = fit_library(training, calibrate=False, velocity="all")
    for n in lib.velocity:
        assert every.velocity[n] == pytest.approx(lib.velocity[n], rel=1e-12)


def test_legs_scope_is_the_root_and_the_legs(training, tmp_path):
    lib = fit_library(training, calibrate=False, velocity="legs")
    model = training[0].model
    want = sorted(set(root_dofs(model).tolist()) | {i for i, n in enumerate(model.dof_names)
                                                   if n.split(".")[0][2:] in ("hip", "knee", "ankle")})
    assert lib.velocity_scope == "legs" and lib.velocity_dofs(model).tolist() == want
    assert not any(n.split(".")[0][2:] in ("shoulder", "elbow") for n in lib.velocity)
    assert lib.make_prior("tangent", model, dynamics="constant-velocity").dofs.tolist() == want
    # each DoF's statistics are its own: the same as with a velocity on every DoF
    every = fit_library(training, calibrate=False, velocity="all")
    for n in lib.velocity:
        assert every.velocity[n] == pytest.approx(lib.velocity[n], rel=1e-12)
    save_library(lib, tmp_path / "legs.json")
    assert load_library(tmp_path / "legs.json").velocity_scope == "legs"


def test_damping_is_the_least_squares_fit_pooled_within_clips(training):
    """ρ = Σ Δ_t Δ_{t-1} / Σ Δ_{t-1}² over both clips' own consecutive differences (never across clips)."""
    lib = fit_library(training, calibrate=False, velocity="all")
    model = training[0].model
    i = model.dof_names.index("l_elbow.Rx")
    num = den = 0.0
    for c in training:
        d = np.diff(c.theta[:, i]) * c.weight
        num += np.sum(d[1:] * d[:-1])
        den += np.sum(d[:-1] ** 2)
    assert lib.velocity["l_elbow.Rx"]["damping"] == pytest.approx(np.clip(num / den, 0, 1), rel=1e-12)


def test_bad_scope(training):
    with pytest.raises(ArgumentError, match="velocity must be one of root, all, legs"):
        fit_library(training, calibrate=False, velocity="arms")


@settings(max_examples=8, deadline=None)
@given(rho=st.floats(0.0, 0.95), amp=st.floats(0.005, 0.05), seed=st.integers(0, 2 ** 16))
def test_damping_and_noises_are_valid_for_any_motion(rho, amp, seed):
    """Whatever the motion, every DoF's damping lies in [0, 1] and its noises are positive and finite."""
    rng = np.random.default_rng(seed)
    m = default_motion(36)
    th = m.theta.copy()
    d = np.zeros_like(th)
    for t in range(1, len(th)):
        d[t] = rho * d[t - 1] + amp * rng.standard_normal(th.shape[1])
    th = th + np.cumsum(d, axis=0)
    lib = fit_library([prepare_training(Motion(m.skeleton, th, m.frame_time), "x")], calibrate=False,
                      velocity="all")
    for v in lib.velocity.values():
        assert 0.0 <= v["damping"] <= 1.0
        assert all(np.isfinite(v[k]) and v[k] > 0 for k in ("noise", "pose_noise")) and v["spread"] >= 0
