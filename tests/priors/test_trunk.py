"""The trunk prior (models/priors/trunk.py): learned from recordings, in the filter's weights, in library files."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack.core.humans import default_human, default_motion
from artrack.core.kinematics import forward_kinematics
from artrack.errors import ArgumentError, LibraryError
from artrack.filter import Tracker
from artrack.observation.likelihood import HalfCylinderLikelihood
from artrack.priors import AngularPrior
from artrack.priors.library.pooled import fit_library, load_library, prepare_training, save_library
from artrack.priors.trunk import (STD_FLOOR, TrunkPrior, TrunkWeighted, at_stance, fit_trunk, hip_dofs,
                                        pool_trunks, prior_dofs, trunk_dofs)
from artrack.simulation.sensor import StereoCamera, simulate_points

HUMAN = default_human()
CAMERA = StereoCamera()
SPINE = ("spine.Rx", "spine.Rz", "spine.Ry")
HIPS = ("l_hip.Rz", "l_hip.Ry", "r_hip.Rz", "r_hip.Ry")


def _trunk(mean=(0.0, 0.0, 0.0), std=(0.1, 0.2, 0.4)):
    return TrunkPrior(SPINE, np.array(mean), np.array(std))


def _lik(sigma=0.03, tau=0.1):
    return HalfCylinderLikelihood(HUMAN, CAMERA.position, sigma=sigma, tau=tau)


def _gauge(theta, a):
    """The pelvis tilted back by ``a`` (rad) about its left-right axis, the torso bent forward and both thighs
    turned back by as much: the same torso and legs in the world, the hips moved by their offset alone."""
    g = np.array(theta, float).copy()
    g[HUMAN.dof_index("pelvis.Rx")] -= a
    g[HUMAN.dof_index("spine.Rx")] += a
    for hip in ("l_hip.Rx", "r_hip.Rx"):
        g[HUMAN.dof_index(hip)] += a
    return g


def test_the_trunk_is_the_spine_joint():
    assert trunk_dofs(HUMAN) == SPINE


def test_the_prior_weighs_the_spine_and_the_hips_abduction_and_twist_not_their_flexion():
    assert hip_dofs(HUMAN) == HIPS
    assert prior_dofs(HUMAN) == SPINE + HIPS
    assert prior_dofs(HUMAN, hips=False) == SPINE
    other = HUMAN.replace(joint_names=tuple("torso" if n == "spine" else n for n in HUMAN.joint_names))
    assert prior_dofs(other) == () and hip_dofs(other) == HIPS  # no trunk joint: no prior at all


def test_fit_of_the_hips_is_the_mean_and_std_of_their_abduction_and_twist():
    a = HUMAN.zero_pose()[None].repeat(4, 0)
    a[:, HUMAN.dof_index("l_hip.Ry")] = [0.0, 0.1, 0.2, 0.5]
    a[:, HUMAN.dof_index("r_hip.Rz")] = [-0.2, -0.2, 0.2, 0.2]
    a[:, HUMAN.dof_index("l_hip.Rx")] = [-0.8, 0.0, 0.3, 0.5]  # the flexion: not weighed
    t = fit_trunk(HUMAN, [a])
    assert t.dof_names == SPINE + HIPS
    ry = np.array([0.0, 0.1, 0.2, 0.5])
    np.testing.assert_allclose(t.mean_of(HIPS), [0.0, ry.mean(), 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(t.std[3:], [STD_FLOOR, ry.std(), 0.2, STD_FLOOR])
    np.testing.assert_allclose(t.mean_of(("spine.Ry", "spine.Rx")), [0.0, 0.0])
    with pytest.raises(ArgumentError, match="no DoF 'l_hip.Rx'"):
        t.mean_of(("l_hip.Rx",))


def test_the_cloud_cannot_see_a_straight_legs_twist_and_the_prior_decides_it():
    # a thigh's skin is a cylinder about the thigh: twisting a straight leg moves no joint and no skin,
    # so the points cannot say; the prior learned from upright recordings puts the twist back
    truth = HUMAN.zero_pose()
    pts = simulate_points(HUMAN, truth, CAMERA, np.random.default_rng(3), 800)
    twisted = truth.copy()
    twisted[HUMAN.dof_index("l_hip.Ry")] = 0.6
    twisted[HUMAN.dof_index("r_hip.Ry")] = -0.6
    G = np.stack([truth, twisted])
    np.testing.assert_allclose(forward_kinematics(HUMAN, twisted), forward_kinematics(HUMAN, truth), atol=1e-12)
    lik = _lik(0.1, 0.25)
    plain = lik.log_likelihood(G, pts)
    assert abs(plain[1] - plain[0]) < 1e-9
    upright = truth[None].repeat(3, 0)
    upright[:, HUMAN.dof_index("l_hip.Ry")] = [-0.1, 0.0, 0.1]
    prior = fit_trunk(HUMAN, [upright])  # l_hip.Ry: std 0.0816, r_hip.Ry: the floor 0.05
    weighted = TrunkWeighted(lik, prior, HUMAN).log_likelihood(G, pts)
    np.testing.assert_allclose(weighted[1] - weighted[0], -0.5 * ((0.6 / np.sqrt(2 / 300)) ** 2 + (0.6 / 0.05) ** 2))


def test_at_stance_takes_the_hips_means_from_the_start_pose_and_keeps_the_rest():
    prior = TrunkPrior(SPINE + HIPS, np.array([0.1, -0.1, 0.2, 0.18, 0.09, -0.10, -0.15]),
                       np.array([0.1, 0.2, 0.3, 0.21, 0.37, 0.21, 0.25]), frames=40)
    start = HUMAN.zero_pose()
    for n, v in zip(HIPS, (-0.03, 0.01, 0.06, -0.02)):
        start[HUMAN.dof_index(n)] = v
    start[HUMAN.dof_index("spine.Rx")] = 0.4  # the spine's mean stays the library's
    own = at_stance(prior, HUMAN, start)
    np.testing.assert_array_equal(own.mean_of(HIPS), [-0.03, 0.01, 0.06, -0.02])
    np.testing.assert_array_equal(own.mean_of(SPINE), [0.1, -0.1, 0.2])
    np.testing.assert_array_equal(own.std, prior.std)
    assert own.dof_names == prior.dof_names and own.frames == 40
    np.testing.assert_array_equal(prior.mean[3:], [0.18, 0.09, -0.10, -0.15])  # the library's is untouched
    spine_only = _trunk()
    assert at_stance(spine_only, HUMAN, start) is spine_only  # an older file's prior: nothing to centre
    with pytest.raises(ArgumentError, match="one pose"):
        at_stance(prior, HUMAN, np.stack([start, start]))


def test_fit_is_the_mean_and_std_of_every_frame_floored():
    a = HUMAN.zero_pose()[None].repeat(4, 0)
    a[:, HUMAN.dof_index("spine.Rx")] = [0.0, 0.2, 0.4, 0.6]
    b = HUMAN.zero_pose()[None].repeat(2, 0)
    b[:, HUMAN.dof_index("spine.Rx")] = [0.3, 0.3]
    b[:, HUMAN.dof_index("spine.Ry")] = [1.0, 1.2]
    t = fit_trunk(HUMAN, [a, b], hips=False)
    x = np.array([0.0, 0.2, 0.4, 0.6, 0.3, 0.3])
    y = np.array([0, 0, 0, 0, 1.0, 1.2])
    np.testing.assert_allclose(t.mean, [x.mean(), 0.0, y.mean()])
    np.testing.assert_allclose(t.std, [x.std(), STD_FLOOR, y.std()])  # spine.Rz never moved: the floor
    assert t.dof_names == SPINE and t.frames == 6


def test_fit_skips_non_finite_frames_and_another_skeleton_has_none():
    a = HUMAN.zero_pose()[None].repeat(3, 0)
    a[1, HUMAN.dof_index("spine.Rx")] = np.nan
    assert fit_trunk(HUMAN, [a]).frames == 2
    assert fit_trunk(HUMAN, []) is None
    other = HUMAN.replace(joint_names=tuple("torso" if n == "spine" else n for n in HUMAN.joint_names))
    assert fit_trunk(other, [a]) is None


def test_log_density_is_the_gaussian_exponent():
    t = _trunk(mean=(0.1, 0.0, -0.2))
    th = HUMAN.zero_pose()[None].repeat(2, 0)
    th[1, HUMAN.dof_index("spine.Rx")] = 0.3   # +2 std
    th[1, HUMAN.dof_index("spine.Rz")] = -0.2  # -1 std
    th[1, HUMAN.dof_index("spine.Ry")] = 0.2   # +1 std
    th[1, HUMAN.dof_index("l_elbow.Rx")] = -1.0  # not the trunk's
    expect0 = -0.5 * ((0.1 / 0.1) ** 2 + (0.2 / 0.4) ** 2)
    np.testing.assert_allclose(t.log_density(th, HUMAN), [expect0, -0.5 * (4 + 1 + 1)])


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-0.7, 0.7), min_size=3, max_size=3), st.floats(0.01, 1.0))
def test_log_density_is_zero_at_the_mean_and_falls_away_from_it(delta, k):
    t = _trunk(mean=(0.05, -0.02, 0.1))
    at = HUMAN.zero_pose()
    at[[HUMAN.dof_index(n) for n in SPINE]] = t.mean
    off = at.copy()
    off[[HUMAN.dof_index(n) for n in SPINE]] += np.array(delta)
    closer = at.copy()
    closer[[HUMAN.dof_index(n) for n in SPINE]] += k * np.array(delta)
    ld = t.log_density(np.stack([at, closer, off]), HUMAN)
    assert ld[0] == 0.0
    assert ld[2] <= ld[1] + 1e-12 <= 1e-12


@pytest.mark.parametrize("kw, match", [
    ({"mean": np.array([0.0, np.nan, 0.0])}, "finite"),
    ({"std": np.array([0.1, 0.0, 0.1])}, "positive"),
    ({"std": np.array([0.1, 0.1])}, "one mean and one std"),
    ({"dof_names": ()}, "one mean and one std"),
])
def test_bad_trunk_priors_say_what_is_wrong(kw, match):
    args = {"dof_names": SPINE, "mean": np.zeros(3), "std": np.full(3, 0.1), **kw}
    with pytest.raises(ArgumentError, match=match):
        TrunkPrior(**args)


def test_a_trunk_prior_for_dofs_the_skeleton_lacks_is_refused():
    t = TrunkPrior(("waist.Rx",), np.zeros(1), np.ones(1))
    with pytest.raises(ArgumentError, match="no DoF 'waist.Rx'"):
        TrunkWeighted(_lik(), t, HUMAN)


def test_json_round_trip_and_bad_json():
    t = _trunk(mean=(0.1, 0.2, 0.3))
    back = TrunkPrior.from_json(json.loads(json.dumps(t.to_json())))
    assert back.dof_names == t.dof_names
    np.testing.assert_array_equal(back.mean, t.mean)
    np.testing.assert_array_equal(back.std, t.std)
    for bad, match in (([1, 2], "an object"), ({"dofs": list(SPINE), "mean": [0, 0, "x"], "std": [1, 1, 1]},
                                                "'mean' must be a list of numbers"),
                       ({"dofs": [1, 2, 3], "mean": [0, 0, 0], "std": [1, 1, 1]}, "list of names")):
        with pytest.raises(ArgumentError, match=match):
            TrunkPrior.from_json(bad)


def test_pooling_weighs_each_prior_by_its_frames():
    a = TrunkPrior(SPINE, np.array([0.0, 0.0, 0.0]), np.array([0.1, 0.1, 0.1]), frames=3)
    b = TrunkPrior(SPINE, np.array([0.4, 0.0, 0.0]), np.array([0.1, 0.1, 0.1]), frames=1)
    p = pool_trunks([a, b, None])
    np.testing.assert_allclose(p.mean, [0.1, 0.0, 0.0])
    # within-variance 0.01 plus the means' spread 0.75 * 0.1^2 + 0.25 * 0.3^2 = 0.03
    np.testing.assert_allclose(p.std, [np.sqrt(0.04), 0.1, 0.1])
    assert p.frames == 4
    assert pool_trunks([None]) is None


def test_weighted_likelihood_adds_the_log_density_and_delegates_the_rest():
    lik = _lik()
    t = _trunk()
    w = TrunkWeighted(lik, t, HUMAN)
    th = np.stack([HUMAN.zero_pose(), _gauge(HUMAN.zero_pose(), 0.3)])
    pts = simulate_points(HUMAN, HUMAN.zero_pose(), CAMERA, np.random.default_rng(0), 400)
    np.testing.assert_allclose(w.log_likelihood(th, pts), lik.log_likelihood(th, pts) + t.log_density(th, HUMAN))
    np.testing.assert_allclose(w(th[0], pts), w.log_likelihood(th[:1], pts))
    assert w.data is lik and w.tau == lik.tau and np.array_equal(w.radii, lik.radii)
    # the filter must take the angles path: the prior needs the angles, not only the positions
    assert not hasattr(w, "log_likelihood_positions")


def test_the_cloud_cannot_see_the_pelvis_tilt_and_the_trunk_prior_decides_it():
    # a person facing the camera; the same torso and legs with the pelvis tilted back by up to 0.4 rad
    # moves only the hips (6 cm below the pelvis point): the points barely tell, and the skin's pull towards
    # the camera even favours the tilt (the hips come forward). The trunk prior puts the bend back.
    # The filter's tempered likelihood (TrackConfig: sigma 0.1 m, tau 0.25 m).
    truth = HUMAN.zero_pose()
    pts = simulate_points(HUMAN, truth, CAMERA, np.random.default_rng(1), 800)
    A = np.array([0.0, 0.2, 0.4])
    G = np.stack([_gauge(truth, a) for a in A])
    moved = np.linalg.norm(forward_kinematics(HUMAN, G) - forward_kinematics(HUMAN, truth), axis=-1).max(axis=1)
    assert moved[2] < 0.025  # only the hips move, by less than 2.5 cm
    lik = _lik(0.1, 0.25)
    w = TrunkWeighted(lik, _trunk(std=(0.1, 0.1, 0.1)), HUMAN)
    plain = lik.log_likelihood(G, pts) - lik.log_likelihood(truth, pts)
    weighted = w.log_likelihood(G, pts) - w.log_likelihood(truth, pts)
    assert plain[1] > 0 and plain[2] > 0  # the tilted pelvis explains the points better ...
    assert np.max(plain) < 3  # ... by a few nats over 800 points
    assert np.argmax(weighted) == 0 and weighted[2] < -5


def test_the_tracker_reports_the_likelihood_without_the_prior():
    truth = HUMAN.zero_pose()
    pts = simulate_points(HUMAN, truth, CAMERA, np.random.default_rng(2), 300)
    lik = _lik()
    w = TrunkWeighted(lik, _trunk(std=(0.05, 0.05, 0.05)), HUMAN)
    prior = AngularPrior(HUMAN, np.full(HUMAN.n_dof, 1e-4))
    start = _gauge(truth, 0.2)  # a pose the prior charges 8 nats
    tr = Tracker(HUMAN, prior, w, 20, np.random.default_rng(0), start)
    est = tr.step(pts)
    np.testing.assert_allclose(est.log_likelihood, lik.log_likelihood(est.theta[None], pts)[0])
    assert est.log_likelihood > w.log_likelihood(est.theta[None], pts)[0] + 1.0


# --------------------------------------------------------------------------- in library files
@pytest.fixture(scope="module")
def library():
    clip = prepare_training(default_motion(40), "a")
    return fit_library([clip], calibrate=False)


def test_a_library_learns_its_recordings_trunk(library):
    clip = prepare_training(default_motion(40), "a")
    expect = fit_trunk(HUMAN, [clip.theta])
    got = library.trunk_prior
    np.testing.assert_allclose(got.mean, expect.mean)
    np.testing.assert_allclose(got.std, expect.std)


def test_library_files_keep_the_trunk_and_older_files_have_none(tmp_path, library):
    path = tmp_path / "priors.json"
    save_library(library, path)
    back = load_library(path)
    assert back == library
    np.testing.assert_allclose(back.trunk_prior.std, library.trunk_prior.std)
    d = json.loads(path.read_text())
    del d["trunk"]  # a file written before the trunk prior
    path.write_text(json.dumps(d))
    assert load_library(path).trunk_prior is None
    assert replace(library, trunk=None).trunk_prior is None


@pytest.mark.parametrize("trunk, match", [
    ({"dofs": list(SPINE), "mean": [0, 0], "std": [1, 1, 1]}, "one mean and one std"),
    ({"dofs": list(SPINE), "mean": [0, 0, 0], "std": [1, -1, 1]}, "positive"),
    ({"dofs": ["waist.Rx"], "mean": [0], "std": [1]}, "DoFs the library does not have"),
    ("spine", "an object"),
])
def test_a_malformed_trunk_in_a_library_names_the_file(tmp_path, library, trunk, match):
    path = tmp_path / "priors.json"
    save_library(library, path)
    d = json.loads(path.read_text())
    d["trunk"] = trunk
    path.write_text(json.dumps(d))
    with pytest.raises(LibraryError, match=f"priors.json: .*{match}"):
        load_library(path)


# --------------------------------------------------------------------------- the move the points cannot see
def test_resplit_keeps_every_bone_but_the_pelvis_where_it_was():
    from artrack.priors.trunk import resplit_trunk

    rng = np.random.default_rng(0)
    th = HUMAN.zero_pose()[None].repeat(6, 0) + rng.normal(0.0, 0.2, (6, HUMAN.n_dof))  # inside the box
    th[:, :3] = rng.normal(0.0, 1.0, (6, 3))
    th[:, HUMAN.dof_index("pelvis.Ry")] += 17.0  # a person who has turned almost three times
    th = HUMAN.clip(th)
    target = np.array([0.1, -0.05, 0.02])
    out = resplit_trunk(HUMAN, th, target)
    np.testing.assert_allclose(out[:, [HUMAN.dof_index(n) for n in SPINE]], np.broadcast_to(target, (6, 3)))
    p0, r0 = forward_kinematics(HUMAN, th, rotations=True)
    p1, r1 = forward_kinematics(HUMAN, out, rotations=True)
    pelvis = HUMAN.index("pelvis")
    for j, name in enumerate(HUMAN.joint_names):
        if j != pelvis:  # every joint but the root keeps its orientation in the world
            np.testing.assert_allclose(r1[:, j], r0[:, j], atol=1e-9, err_msg=name)
    legs = [HUMAN.index(n) for n in ("l_hip", "l_knee", "l_ankle", "r_hip", "r_knee", "r_ankle")]
    upper = [j for j in range(HUMAN.n_joints) if j not in legs]
    np.testing.assert_allclose(p1[:, upper], p0[:, upper], atol=1e-9)  # the torso, arms and head stay
    # the legs move with the hips' offsets alone: rigidly, by less than the offsets' length times the turn
    shift = p1[:, legs] - p0[:, legs]
    np.testing.assert_allclose(shift[:, :3], np.repeat(shift[:, :1], 3, axis=1), atol=1e-9)
    assert np.all(np.abs(out[:, HUMAN.dof_index("pelvis.Ry")] - th[:, HUMAN.dof_index("pelvis.Ry")]) < np.pi)
    np.testing.assert_array_equal(out[:, :3], th[:, :3])  # the root's position is kept
    np.testing.assert_allclose(resplit_trunk(HUMAN, th[0], target), out[0])


def test_resplit_of_the_gauge_gives_the_upright_pelvis_back():
    from artrack.priors.trunk import resplit_trunk

    truth = HUMAN.zero_pose()
    back = resplit_trunk(HUMAN, _gauge(truth, 0.5), np.zeros(3))
    np.testing.assert_allclose(back, truth, atol=1e-9)
    with pytest.raises(ArgumentError, match="3 angles"):
        resplit_trunk(HUMAN, truth, [0.0, 0.0])


@pytest.mark.parametrize("seed", [0, 1])
def test_the_recovery_brings_a_tilted_pelvis_back_with_the_trunk_prior(seed):
    # a track that drifted into the pelvis tilted back by 0.6 rad under a torso bent forward as much: the
    # torso's search alone cannot leave it (the tilt drags the legs along), the resplit start can
    from artrack.filter.recovery import BodyPartRecovery

    truth = HUMAN.zero_pose()
    pts = simulate_points(HUMAN, truth, CAMERA, np.random.default_rng(seed), 800)
    w = TrunkWeighted(_lik(0.1, 0.25), _trunk(std=(0.15, 0.15, 0.15)), HUMAN)
    tilt = HUMAN.dof_index("pelvis.Rx")
    found = {}
    for resplit in (False, True):
        r = BodyPartRecovery(HUMAN, w, resplit=resplit)
        theta = _gauge(truth, 0.6)
        for k in range(3):
            theta, _ = r.search(theta, pts, np.random.default_rng(seed + 10 * k))
        found[resplit] = abs(theta[tilt])
    assert found[True] < 0.15 < 0.4 < found[False]  # measured: 0.02-0.05 against 0.53-0.63 (seeds 0-3)
    assert BodyPartRecovery(HUMAN, _lik()).trunk is None  # a plain likelihood: no resplit start
    # a prior that weighs the hips too (what libraries now learn) resplits to its spine's mean alone
    hips = TrunkPrior(SPINE + HIPS, np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]), np.full(7, 0.2))
    r = BodyPartRecovery(HUMAN, TrunkWeighted(_lik(), hips, HUMAN))
    assert r.trunk is hips
    np.testing.assert_array_equal(r.trunk_mean, [0.1, 0.2, 0.3])
    with pytest.raises(ArgumentError, match="resplit"):
        BodyPartRecovery(HUMAN, w, resplit="yes")
