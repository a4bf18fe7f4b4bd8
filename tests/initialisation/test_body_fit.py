"""The bone-length fit of a stranger (models/body_fit.py)."""

import numpy as np
import pytest

from artrack.core.humans import default_human
from artrack.core.kinematics import forward_kinematics
from artrack.errors import ArgumentError
from artrack.initialisation.body_fit import PARAMETERS, _Tree, body_from_parameters, builtin_parameters, fit_body
from artrack.initialisation.start import scaled_human, stature


def test_builtin_parameters_give_the_builtin_human():
    d = default_human()
    m = body_from_parameters(builtin_parameters(1.75), 1.75)
    np.testing.assert_allclose(m.offsets, d.offsets, atol=1e-12)
    np.testing.assert_allclose(m.radii, d.radii, atol=1e-12)
    # scaled: the same as scaling the built-in human (offsets and radii)
    s = scaled_human(1.3)
    m = body_from_parameters(builtin_parameters(1.3), 1.3)
    np.testing.assert_allclose(m.offsets, s.offsets, atol=1e-12)
    np.testing.assert_allclose(m.radii, s.radii, atol=1e-12)


def test_tree_walk_equals_forward_kinematics():
    rng = np.random.default_rng(0)
    p = builtin_parameters(1.6) * rng.uniform(0.8, 1.2, len(PARAMETERS))
    m = body_from_parameters(p, 1.6)
    base = scaled_human(1.6)  # other offsets: the rotations do not depend on them
    theta = m.clip(rng.normal(0.0, 0.6, (4, m.n_dof)))
    _, R = forward_kinematics(base, theta, rotations=True)
    tree = _Tree(base, 1.6)
    off = tree.offsets(p)
    np.testing.assert_allclose(off, m.offsets, atol=1e-12)
    np.testing.assert_allclose(tree.positions(R, theta[:, :3], off), forward_kinematics(m, theta), atol=1e-12)
    np.testing.assert_allclose(tree.radii(off), m.radii, atol=1e-12)


def _surface_points(model, theta, rng, n=400):
    """Points on the model's capsules (every side: a fused cloud), n per pose."""
    pos = forward_kinematics(model, theta[None])[0]
    b = model.bones
    a, e = pos[b[:, 0]], pos[b[:, 1]]
    L = np.linalg.norm(e - a, axis=1)
    k = rng.choice(len(b), n, p=L * model.radii / np.sum(L * model.radii))
    u = (e - a)[k] / L[k, None]
    w = rng.normal(size=(n, 3))
    w -= np.sum(w * u, axis=1, keepdims=True) * u
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    return a[k] + rng.random(n)[:, None] * (e - a)[k] + model.radii[k, None] * w + rng.normal(0, 0.005, (n, 3))


def test_fit_recovers_other_proportions():
    """A body with longer legs, a shorter torso, narrower shoulders and shorter upper arms than the built-in
    human of the same stature: the fit moves every one of those lengths most of the way to the truth."""
    rng = np.random.default_rng(1)
    h = 1.7
    p0 = builtin_parameters(h)
    f = dict.fromkeys(PARAMETERS, 1.0)
    f.update(thigh=1.12, shank=1.12, shoulder_x=0.8, upper_arm=0.9)
    p_true = p0 * np.array([f[n] for n in PARAMETERS])
    p_true[0] -= (p_true[8] + p_true[9]) - (p0[8] + p0[9])  # the torso gives what the legs gain: one stature
    truth = body_from_parameters(p_true, h)
    start = scaled_human(h)
    assert abs(stature(truth) - stature(start)) < 1e-9
    poses = np.zeros((3, truth.n_dof))
    poses[:, truth.dof_index("pelvis.Ty")] = 0.95
    for t, (lz, rz, lk) in enumerate([(0.4, -0.3, 0.2), (1.2, -0.8, 0.5), (2.0, -1.4, 0.1)]):
        poses[t, truth.dof_index("l_shoulder.Rz")] = lz
        poses[t, truth.dof_index("r_shoulder.Rz")] = rz
        poses[t, truth.dof_index("l_elbow.Rx")] = -0.6 - 0.3 * t  # bent elbows: the elbow is seen
        poses[t, truth.dof_index("r_elbow.Rx")] = -0.9 + 0.3 * t
        poses[t, truth.dof_index("l_knee.Rx")] = lk
    clouds = [_surface_points(truth, th, rng) for th in poses]
    guess = poses + rng.normal(0, 0.03, poses.shape)  # a start a few degrees and centimetres off
    fit = fit_body(start, clouds, guess, h, max_nfev=25)
    got = np.array([fit.parameters[n] for n in PARAMETERS])
    for i in (0, 2, 4, 8, 9):  # torso, shoulder width, upper arm, thigh, shank
        assert abs(got[i] - p_true[i]) < 0.5 * abs(p0[i] - p_true[i]), (PARAMETERS[i], got[i], p_true[i], p0[i])
    assert abs(stature(fit.model) - stature(start)) < 0.01  # the stature held
    assert fit.cost_after < fit.cost_before and fit.model.within_limits(fit.poses).all()


def test_fit_body_checks_its_input():
    m = scaled_human(1.7)
    with pytest.raises(ArgumentError, match="one pose a cloud"):
        fit_body(m, [np.zeros((10, 3))] * 2, np.zeros((1, m.n_dof)), 1.7)
    with pytest.raises(ArgumentError, match="height"):
        fit_body(m, [np.zeros((10, 3))], np.zeros((1, m.n_dof)), -1.0)
