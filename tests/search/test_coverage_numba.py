"""The compiled coverage and free-space charges (search/_coverage_numba.py) against the KD-tree reference."""

import numpy as np
import pytest

from artrack.core.kinematics import forward_kinematics
from artrack.initialisation.start import scaled_human
from artrack.observation.likelihood import HalfCylinderLikelihood
from artrack.search.annealing import SearchScore
from artrack.simulation.sensor import StereoCamera, simulate_points


def _samples(score, theta):
    pos = forward_kinematics(score.model, theta)
    b = score.model.bones
    a, e = pos[:, b[:, 0]], pos[:, b[:, 1]]
    return a[:, :, None, :] + score.t[None, None, :, None] * (e - a)[:, :, None, :]


@pytest.mark.parametrize("skin", ["half", "full"])
def test_the_compiled_charges_equal_the_kd_tree_reference(skin):
    m = scaled_human(1.7)
    cam = StereoCamera.from_look_at((0.4, 1.4, 3.0), (0.0, 1.0, 0.0))
    rng = np.random.default_rng(3)
    truth = m.zero_pose()
    truth[m.dof_index("pelvis.Ty")] = 0.95
    P = simulate_points(m, truth, cam, rng, 300)
    score = SearchScore(m, HalfCylinderLikelihood(m, cam.centre, sigma=0.03, tau=0.10, skin=skin))
    # poses near the truth (most samples on the skin) and far from it (samples in front of the points, behind
    # them, out of reach): every branch of the charges
    theta = np.repeat(truth[None], 40, axis=0)
    theta[:, m.dof_index("pelvis.Tx")] += rng.normal(0, 0.15, 40)
    theta[:, m.dof_index("pelvis.Tz")] += rng.normal(0, 0.3, 40)
    theta[:, m.dof_index("l_shoulder.Rx")] = rng.uniform(-3.0, 0.5, 40)
    theta = m.clip(theta)
    S = _samples(score, theta)
    fast, ref = score.sample_charges(S, P), score.sample_charges_reference(S, P)
    assert fast.shape == S.shape[:3]
    np.testing.assert_allclose(fast, ref, rtol=1e-9, atol=1e-9)
    assert np.any(ref == 0) and np.any(ref > 0)
    if skin == "half":  # some samples were seen through: the free-space term is exercised
        cov = SearchScore(m, HalfCylinderLikelihood(m, cam.centre, sigma=0.03, tau=0.10, skin="full"))
        assert np.any(score.sample_charges_reference(S, P) > cov.sample_charges_reference(S, P) + 1e-9)


def test_the_score_uses_the_compiled_charges():
    m = scaled_human(1.7)
    cam = StereoCamera.from_look_at((0.0, 1.4, 3.0), (0.0, 1.0, 0.0))
    truth = m.zero_pose()
    truth[m.dof_index("pelvis.Ty")] = 0.95
    P = simulate_points(m, truth, cam, np.random.default_rng(0), 300)
    score = SearchScore(m, HalfCylinderLikelihood(m, cam.centre, sigma=0.03, tau=0.10, skin="half"))
    theta = np.repeat(truth[None], 5, axis=0)
    theta[:, m.dof_index("pelvis.Tx")] += np.linspace(-0.2, 0.2, 5)
    fast = score.log_likelihood(theta, P)
    score.sample_charges = score.sample_charges_reference  # the plain path, on this instance only
    np.testing.assert_allclose(fast, score.log_likelihood(theta, P), rtol=1e-12, atol=1e-9)


def _cloud_case(seed, K, M, half):
    rng = np.random.default_rng(seed)
    P = rng.normal(0.0, [0.2, 0.5, 0.15], (K, 3)) + [0.0, 1.0, 0.0]
    S = rng.normal(0.0, [0.3, 0.6, 0.3], (M, 3)) + [0.0, 1.0, 0.0]
    r = rng.uniform(0.03, 0.15, M)
    c = np.array([0.3, 1.2, 3.0]) if half else None
    q = P - (c if half else 0.0)
    depth = np.linalg.norm(q, axis=1)
    rays = q / np.maximum(depth, 1e-300)[:, None] if half else np.zeros((0, 3))
    return S, r, P, rays, depth if half else np.zeros(0), c


@pytest.mark.parametrize("half", [True, False])
@pytest.mark.parametrize("seed,K,M", [(0, 300, 2000), (1, 1, 50), (2, 7, 300), (3, 1000, 500), (4, 40, 1)])
def test_the_slabs_give_the_brute_force_numbers_exactly(seed, K, M, half):
    from artrack.search._coverage_numba import sample_charges, sample_charges_brute

    S, r, P, rays, depth, c = _cloud_case(seed, K, M, half)
    kw = dict(k=4, tau=0.10, sigma=0.03)
    np.testing.assert_array_equal(sample_charges(S, r, P, rays, depth, c, **kw),
                                  sample_charges_brute(S, r, P, rays, depth, c, **kw))


def test_the_slabs_handle_a_flat_cloud_and_samples_beyond_it():
    from artrack.search._coverage_numba import sample_charges, sample_charges_brute

    S, r, P, rays, depth, c = _cloud_case(5, 200, 400, True)
    P[:, :] = P[:1]  # every point the same: no extent on any axis
    q = P - c
    depth = np.linalg.norm(q, axis=1)
    rays = q / depth[:, None]
    S[:50] += 100.0  # samples far from every point
    kw = dict(k=4, tau=0.10, sigma=0.03)
    got = sample_charges(S, r, P, rays, depth, c, **kw)
    np.testing.assert_array_equal(got, sample_charges_brute(S, r, P, rays, depth, c, **kw))
    assert np.all(got[:50] == pytest.approx(0.10 ** 2 / (2 * 0.03 ** 2)))


def test_the_slabs_give_the_same_numbers_on_every_thread_count():
    import numba

    from artrack.observation.threads import using_threads
    from artrack.search._coverage_numba import _charges

    S, r, P, rays, depth, c = _cloud_case(6, 300, 3000, True)
    args = (S, r, P, rays, depth, c, True, 4, 0.10, 0.03)
    with using_threads(1):
        one = _charges(*args)
    with using_threads(numba.config.NUMBA_NUM_THREADS):
        np.testing.assert_array_equal(_charges(*args), one)


def test_bones_still_in_every_pose_are_charged_once_with_the_same_numbers():
    m = scaled_human(1.7)
    cam = StereoCamera.from_look_at((0.4, 1.4, 3.0), (0.0, 1.0, 0.0))
    truth = m.zero_pose()
    truth[m.dof_index("pelvis.Ty")] = 0.95
    P = simulate_points(m, truth, cam, np.random.default_rng(0), 300)
    score = SearchScore(m, HalfCylinderLikelihood(m, cam.centre, sigma=0.03, tau=0.10, skin="half"))
    rng = np.random.default_rng(1)
    theta = np.repeat(truth[None], 30, axis=0)
    arm = m.joint_dofs(("l_shoulder", "l_elbow"))
    theta[:, arm] += rng.normal(0, 0.5, (30, len(arm)))  # one limb moves, the rest sits still
    S = _samples(score, m.clip(theta))
    every = score.sample_charges(S, P)
    np.testing.assert_array_equal(score._charges(S, P), every)
    calls = []
    plain = score.sample_charges
    score.sample_charges = lambda S, P, **kw: calls.append(S.shape) or plain(S, P, **kw)
    np.testing.assert_array_equal(score._charges(S, P), every)
    assert calls[0][0] == 1 and calls[1][1] < S.shape[1] / 3  # the still bones once, the moving ones per pose
    moved = np.repeat(truth[None], 4, axis=0) + rng.normal(0, 0.1, (4, m.n_dof))  # everything moves
    S = _samples(score, m.clip(moved))
    np.testing.assert_array_equal(score._charges(S, P), plain(S, P))
