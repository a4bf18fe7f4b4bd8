"""Per-limb restarts of the start's pose search (models/limbs.py)."""

import numpy as np
import pytest

from artrack.core.kinematics import forward_kinematics
from artrack.search.annealing import SearchScore, _weights_for_ess
from artrack.initialisation.start import scaled_human
from artrack.observation.likelihood import HalfCylinderLikelihood
from artrack.search.limbs import LIMBS, _group_weights, grouped_anneal, limb_configurations, limb_restarts
from artrack.simulation.sensor import StereoCamera, simulate_points


def _fused(model, theta, seed=0, n=500):
    """A cloud fused from four cameras around the person (every side seen)."""
    rng = np.random.default_rng(seed)
    cams = [StereoCamera.from_look_at((3 * np.sin(a), 1.4, 3 * np.cos(a)), (0.0, 1.0, 0.0))
            for a in np.arange(4) * np.pi / 2]
    return np.concatenate([simulate_points(model, theta, c, rng, n) for c in cams])


@pytest.mark.parametrize("limb", list(LIMBS))
def test_limb_configurations_lie_in_the_limits_and_mirror(limb):
    m = scaled_human(1.75)
    dofs, V = limb_configurations(m, limb)
    assert V.shape[1] == len(dofs) == 4
    assert np.all(V >= m.lower[dofs]) and np.all(V <= m.upper[dofs])
    assert len(np.unique(np.round(V, 6), axis=0)) == len(V)  # no duplicates
    assert len(V) == (24 if limb.endswith("arm") else 12)
    if limb.startswith("right"):  # the right side is the left mirrored: Rz and Ry change sign, Rx does not
        _, L = limb_configurations(m, "left" + limb[len("right"):])
        np.testing.assert_allclose(V, L * np.array([-1.0, 1.0, -1.0, 1.0]))


def test_group_weights_are_the_single_anneals_weights_row_by_row():
    ll = np.random.default_rng(0).normal(0.0, 30.0, (6, 24))
    ll[2, 5] = -np.inf  # a particle nothing explains keeps weight 0
    W = _group_weights(ll, 0.5)
    for g in range(6):
        np.testing.assert_allclose(W[g], _weights_for_ess(ll[g], 0.5), atol=1e-12)
    assert W[2, 5] == 0.0


def test_grouped_anneal_refits_each_group_alone_and_never_loses_its_start():
    m = scaled_human(1.75)
    th = m.zero_pose()
    th[m.dof_index("pelvis.Ty")] = 0.95
    P = _fused(m, th)
    lik = SearchScore(m, HalfCylinderLikelihood(m, None, sigma=0.03, tau=0.10, skin="full"))
    dofs, V = limb_configurations(m, "left arm")
    mask = np.zeros(m.n_dof, bool)
    mask[dofs] = True
    X = np.repeat(np.repeat(th[None, None], len(V), 0), 8, 1)
    X[:, :, dofs] = V[:, None]
    best = grouped_anneal(m, lik, P, X, np.random.default_rng(1), 3, mask)
    assert best.shape == (len(V), m.n_dof)
    np.testing.assert_array_equal(np.delete(best, dofs, axis=1), np.delete(X[:, 0], dofs, axis=1))  # held
    assert np.all(lik.log_likelihood(best, P) >= lik.log_likelihood(X[:, 0], P) - 1e-9)


def test_limb_restarts_find_an_arm_the_start_has_wrong():
    # the person holds the left arm forward with the elbow bent, the start has it hanging
    m = scaled_human(1.75)
    true = m.zero_pose()
    true[m.dof_index("pelvis.Ty")] = 0.95
    true[m.dof_index("pelvis.Ry")] = 0.5
    true[m.dof_index("l_shoulder.Rx")] = -1.3
    true[m.dof_index("l_elbow.Rx")] = -1.2
    P = _fused(m, true)
    lik = SearchScore(m, HalfCylinderLikelihood(m, None, sigma=0.03, tau=0.10, skin="full"))
    start = true.copy()
    start[[m.dof_index("l_shoulder.Rx"), m.dof_index("l_elbow.Rx")]] = 0.0
    theta, score, report = limb_restarts(m, lik, P, start, np.random.default_rng(0))
    wrist = m.index("l_wrist")
    err = np.linalg.norm(forward_kinematics(m, theta[None])[0, wrist] - forward_kinematics(m, true[None])[0, wrist])
    assert err < 0.05, err
    assert report["left arm"]["winner"] >= 0 and report["left arm"]["gain"] > 0
    assert score == pytest.approx(float(lik.log_likelihood(theta[None], P)[0]))
    assert score > float(lik.log_likelihood(start[None], P)[0])
    # the other limbs were right already: nothing there gets worse, the right arm stays down
    r = m.index("r_wrist")
    assert np.linalg.norm(forward_kinematics(m, theta[None])[0, r] - forward_kinematics(m, true[None])[0, r]) < 0.05


def test_the_search_score_charges_a_limb_the_camera_saw_through():
    # one camera in front; the person's arms hang. An arm raised before the chest lies on the chest's
    # points (the skin likelihood and the coverage cannot tell), but the camera saw the chest through it
    m = scaled_human(1.75)
    true = m.zero_pose()
    true[m.dof_index("pelvis.Ty")] = 0.95
    cam = StereoCamera.from_look_at((0.0, 1.3, 3.0), (0.0, 1.0, 0.0))
    P = simulate_points(m, true, cam, np.random.default_rng(0), 800)
    half = SearchScore(m, HalfCylinderLikelihood(m, cam.centre, sigma=0.03, tau=0.10, skin="half"))
    S_true = half._free_space(_samples(m, half, true), P)
    assert S_true.sum() < 1.0  # nothing the camera saw lies behind the true body
    raised = true.copy()
    raised[m.dof_index("l_shoulder.Rx")] = -1.2  # the left arm forward, before the body
    raised[m.dof_index("l_shoulder.Rz")] = -0.5  # and across the chest
    S = half._free_space(_samples(m, half, raised), P)
    arm = [i for i, (a, b) in enumerate(m.bones) if m.joint_names[b] in ("l_elbow", "l_wrist")]
    assert S[0, arm].sum() > 20.0 and S[0, arm].sum() > 10 * S_true.sum()
    # the full skin (no camera) has no such term
    full = SearchScore(m, HalfCylinderLikelihood(m, None, sigma=0.03, tau=0.10, skin="full"))
    assert not hasattr(full, "_rays") or full._rays[0] is None
    full.log_likelihood(raised[None], P)
    assert full._rays[0] is None


def _samples(model, score, theta):
    pos = forward_kinematics(model, theta[None])
    b = model.bones
    a, e = pos[:, b[:, 0]], pos[:, b[:, 1]]
    return a[:, :, None, :] + score.t[None, None, :, None] * (e - a)[:, :, None, :]
