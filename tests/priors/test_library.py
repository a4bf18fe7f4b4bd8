"""The prior library: learning by name, files, calibration, held-out clips, and second-order dynamics."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from artrack.core.humans import default_human, default_motion
from ..conftest import needs_data
from artrack.core.motion import Motion
from artrack.errors import LibraryError
from artrack.filter import Tracker
from artrack.priors import AngularPrior, ConstantVelocityPrior
from artrack.priors.library.calibration import one_step_spread
from artrack.priors.state.dynamics import root_dofs
from artrack.priors.library.pooled import (PriorLibrary, default_library, fit_library, load_library,
                                           prepare_training, save_library, stature)


@pytest.fixture(scope="module")
def training():
    """Two short clips of the built-in motion (already on the tracking model: no fitting)."""
    a = prepare_training(default_motion(48), "a")
    m = default_motion(60)
    th = m.theta.copy()
    th[:, 0] += 2.0  # another place in the room: far from clip a's last frame
    b = prepare_training(Motion(m.skeleton, th, m.frame_time), "b")
    return [a, b]


@pytest.fixture(scope="module")
def library(training):
    return fit_library(training, calibrate=False, attribution=["built-in motion"])


def test_round_trip(tmp_path, library, training):
    path = tmp_path / "priors.json"
    save_library(library, path)
    back = load_library(path)
    assert back == library
    assert back.path == str(path) and back.source == f"library:{path} (2 clips)"
    cal = fit_library(training, calibrate=True, calibration_frames=16, calibration_samples=3)
    save_library(cal, path)
    assert load_library(path) == cal
    assert set(cal.calibration) == {"angular", "projected", "tangent"}


def test_bad_files_name_the_file(tmp_path, library):
    path = tmp_path / "priors.json"
    path.write_text("{not json")
    with pytest.raises(LibraryError, match="priors.json.*not valid JSON"):
        load_library(path)
    save_library(library, path)
    d = json.loads(path.read_text())
    d["format_version"] = 99
    path.write_text(json.dumps(d))
    with pytest.raises(LibraryError, match="priors.json.*format version 99"):
        load_library(path)
    d = json.loads(path.read_text())
    d["format_version"] = 1
    d["dof_names"] = [n.replace("l_knee", "LeftKnee") for n in d["dof_names"]]
    path.write_text(json.dumps(d))
    with pytest.raises(LibraryError, match="priors.json.*another skeleton"):
        load_library(path)
    d = json.loads(path.read_text())
    d["dof_names"] = list(default_human().dof_names)
    d["variances"]["random-walk"]["dofs"]["l_knee.Rx"] = -1
    path.write_text(json.dumps(d))
    with pytest.raises(LibraryError, match=r"priors.json.*l_knee\.Rx"):
        load_library(path)
    with pytest.raises(LibraryError, match="missing.json"):
        load_library(tmp_path / "missing.json")


def test_pools_within_clips_only(training, library):
    """The random walk's second moments pool each clip's own differences; never across clips."""
    a, b = training
    i = a.model.dof_names.index("l_elbow.Rx")
    da, db = np.diff(a.theta[:, i]), np.diff(b.theta[:, i])
    expect = (np.sum(da ** 2) + np.sum(db ** 2)) / (len(da) + len(db))
    assert library.variances["random-walk"]["dofs"]["l_elbow.Rx"] == pytest.approx(expect, rel=1e-12)
    # the 2 m jump between the clips' places would dominate a difference across the boundary
    tx = library.variances["random-walk"]["dofs"]["pelvis.Tx"] * a.stature ** 2
    assert tx < 0.01


def test_held_out_clip_is_never_used(training):
    """A poisoned clip, held out, changes nothing in the library of the others."""
    from artrack.experiments.generalise import held_out_library

    a, b = training
    poison = replace(b, name="poison", theta=b.theta + np.random.default_rng(1).normal(0, 0.3, b.theta.shape),
                     truth=b.truth * 10)
    clean = fit_library([a, b], calibrate=True, calibration_frames=16, calibration_samples=3)
    held = held_out_library({"a": a, "b": b, "poison": poison}, "poison", calibration_frames=16,
                            calibration_samples=3)
    assert held.variances == clean.variances and held.velocity == clean.velocity
    assert held.calibration == clean.calibration
    assert [c["name"] for c in held.provenance["clips"]] == ["a", "b"]


def test_size_independent(library):
    """Spatial variances scale with the stature² of the tracked body."""
    model = default_human()
    big = model.replace(offsets=model.offsets * 1.2)
    p, q = library.make_prior("projected", model), library.make_prior("projected", big)
    assert stature(big) == pytest.approx(1.2 * stature(model))
    np.testing.assert_allclose(q.variances, np.maximum(p.variances * 1.44, 1e-8), rtol=1e-9)
    a, b = library.make_prior("angular", model), library.make_prior("angular", big)
    rot = np.asarray(model.dof_kind) == 0
    np.testing.assert_allclose(a.variances[rot], b.variances[rot])


def test_make_prior_other_skeleton_is_refused(library):
    model = default_human()
    other = model.replace(dof_names=tuple(n.replace("l_knee", "knee_L") for n in model.dof_names))
    with pytest.raises(LibraryError, match="another skeleton"):
        library.make_prior("angular", other)


@needs_data
def test_calibration_reduces_spread_mismatch(data_dir):
    """On training recordings the calibrated priors' one-frame spread per end-effector is nearer the data's."""
    from artrack.io.bvh import read_bvh
    from artrack.priors.library.calibration import _one_step_frames

    clips = [prepare_training(read_bvh(data_dir / "bandai" / f)) for f in
             ("bye_normal_001.bvh", "kick_normal_001.bvh")]
    raw = fit_library(clips, calibrate=False)
    cal = fit_library(clips, calibrate=True, calibration_frames=60, calibration_samples=6)
    data = _one_step_frames(clips, "random-walk", 60, np.random.default_rng(5))
    for name in ("angular", "tangent"):
        # the per-point correction alone (factor 1): the spread it was fitted to match
        points_only = replace(cal, calibration={name: {"random-walk": {
            "factor": 1.0, "points": cal.calibration[name]["random-walk"]["points"]}}})
        e0, p0, _ = one_step_spread(raw, name, "random-walk", data, 6, np.random.default_rng(0))
        e1, p1, _ = one_step_spread(points_only, name, "random-walk", data, 6, np.random.default_rng(0))
        before, after = np.mean(np.abs(np.log(p0 / e0))), np.mean(np.abs(np.log(p1 / e1)))
        # the angular prior's shoulders and hips have no DoF of their own to correct: a smaller gain
        assert after < (0.85 if name == "angular" else 0.6) * before, (name, before, after)


class _PelvisLikelihood:
    """log p(Z | θ): a Gaussian on the pelvis position, the only point of Z."""

    def __init__(self, model, sigma=0.02):
        self.model, self.sigma = model, sigma

    def log_likelihood(self, theta, points):
        from artrack.core.kinematics import forward_kinematics

        p = forward_kinematics(self.model, np.atleast_2d(theta))[:, 0]
        return -0.5 * np.sum((p - points[0]) ** 2, axis=1) / self.sigma ** 2


def test_constant_velocity_follows_a_walk():
    """A subject translating 3 cm a frame: the second-order prior keeps up, the random walk falls behind."""
    model = default_human()
    D = model.n_dof
    base = AngularPrior(model, np.full(D, 1e-4))
    C = root_dofs(model)
    cv = ConstantVelocityPrior(base, C, damping=1.0, spread=0.03, noise=0.002)
    start = model.zero_pose()
    truth = np.array([[0.03 * (t + 1), 0.0, 0.0] for t in range(30)])
    errors = {}
    for label, prior in (("rw", base), ("cv", cv)):
        tr = Tracker(model, prior, _PelvisLikelihood(model), 60, np.random.default_rng(0), start)
        est = [tr.step(truth[t][None]) for t in range(len(truth))]
        errors[label] = np.mean([np.linalg.norm(e.positions[0] - truth[t]) for t, e in enumerate(est)])
    assert errors["cv"] < 0.25 * errors["rw"], errors
    assert errors["cv"] < 0.03


class _TaggingPrior:
    """Writes each particle's state into its pose (root x), so a broken pairing shows."""

    def __init__(self, model):
        self.skeleton = model

    def init_state(self, particles, rng):
        return np.arange(len(particles), dtype=float)[:, None] * 0.01

    def sample_state(self, theta, state, rng):
        th = np.array(theta, copy=True)
        th[:, 0] = state[:, 0]
        return th, state

    def sample(self, theta, rng):
        return theta


class _RandomLikelihood:
    def log_likelihood(self, theta, points):
        return np.random.default_rng(len(theta) + int(1e3 * theta[0, 0])).normal(0, 3, len(theta))


def test_resampling_keeps_velocities_with_their_particles():
    model = default_human()
    tr = Tracker(model, _TaggingPrior(model), _RandomLikelihood(), 40, np.random.default_rng(3))
    for _ in range(3):
        e = tr.step(np.zeros((1, 3)))
        assert e.resampled
        np.testing.assert_array_equal(tr.particles[:, 0], tr.state[:, 0])
    assert len(np.unique(tr.state[:, 0])) < 40  # resampling did duplicate and drop particles


def test_first_order_prior_has_no_state():
    model = default_human()
    tr = Tracker(model, AngularPrior(model, np.full(model.n_dof, 1e-4)), _RandomLikelihood(), 8,
                 np.random.default_rng(0))
    assert tr.state is None
    tr.step(np.zeros((1, 3)))
    assert tr.state is None


def test_bundled_library():
    lib = default_library()
    assert isinstance(lib, PriorLibrary)
    assert lib.source.startswith("library:artrack-") and lib.n_clips >= 1
    text = " ".join(lib.provenance["attribution"])
    assert "CC BY-NC 4.0" in text and "NSF EIA-0196217" in text
    model = default_human()
    for name in ("angular", "projected", "tangent"):
        for dyn in ("random-walk", "constant-velocity"):
            p = lib.make_prior(name, model, dynamics=dyn, frame_time=1 / 60)
            out = p.sample(np.repeat(model.zero_pose()[None], 3, axis=0), np.random.default_rng(0))
            assert out.shape == (3, model.n_dof) and np.all(model.within_limits(out, atol=1e-9))
