"""The overlap term of the start's search score (models/overlap.py)."""

import numpy as np
import pytest

from artrack.core.kinematics import forward_kinematics
from artrack.search.annealing import SearchScore
from artrack.initialisation.start import scaled_human
from artrack.observation.likelihood import HalfCylinderLikelihood
from artrack.search.overlap import Overlap, overlap_pairs

T = (np.arange(5) + 0.5) / 5  # the search score's samples on a bone's axis


def _bone(model, child):
    return int(np.flatnonzero(model.bones[:, 1] == model.index(child))[0])


def test_the_pairs_are_each_arm_against_the_trunk_and_the_other_arm_and_each_leg_against_the_other():
    m = scaled_human(1.75)
    mv, ot = overlap_pairs(m)
    got = {(m.joint_names[m.bones[a, 1]], m.joint_names[m.bones[b, 1]]) for a, b in zip(mv, ot)}
    want = set()
    for s, o in (("l", "r"), ("r", "l")):
        for a in (f"{s}_elbow", f"{s}_wrist"):
            want |= {(a, "neck"), (a, "head"), (a, f"{o}_elbow"), (a, f"{o}_wrist")}
        for a in (f"{s}_knee", f"{s}_ankle"):
            want |= {(a, f"{o}_knee"), (a, f"{o}_ankle")}
    assert got == want and len(mv) == 24


def test_the_rest_pose_costs_nothing():
    # the built-in's hanging arms touch the torso's solid (by about 1 cm at the shoulder): that overlap is
    # the model's own proportions, the baseline, and is not charged
    m = scaled_human(1.6)
    ov = Overlap(m, T, 0.01, 0.10)
    assert np.all(ov.rest_depth >= 0.0)
    touching = {(m.joint_names[m.bones[a, 1]], m.joint_names[m.bones[b, 1]])
                for a, b, d in zip(ov.movers, ov.others, ov.rest_depth.max(axis=1)) if d > 0}
    assert touching == {("l_elbow", "neck"), ("r_elbow", "neck"), ("l_wrist", "neck"), ("r_wrist", "neck")}
    assert ov.charge(forward_kinematics(m, m.zero_pose()[None]))[0] == 0.0
    # lifted sideways, the arms leave the torso: still nothing
    th = m.zero_pose()
    th[[m.dof_index("l_shoulder.Rz"), m.dof_index("r_shoulder.Rz")]] = (0.5, -0.5)
    assert ov.charge(forward_kinematics(m, th[None]))[0] == 0.0


def test_two_crossing_forearms_are_charged_by_hand():
    # every joint far apart except the two forearms, which cross 3 cm apart: the left along x through the
    # origin, the right along z at y = 3 cm. The solids (radius r each) overlap where a sample's distance to
    # the other axis, sqrt(x^2 + 0.03^2), is under 2r.
    m = scaled_human(1.75)
    r = m.radii[_bone(m, "l_wrist")]
    assert r == pytest.approx(m.radii[_bone(m, "r_wrist")])
    pos = np.zeros((1, m.n_joints, 3))
    for i in range(m.n_joints):
        pos[0, i] = (0.0, 10.0 + 3.0 * i, 0.0)  # the trunk and the legs far up
    pos[0, m.index("l_shoulder")] = (-5.0, 0.0, 0.0)
    pos[0, m.index("l_elbow")] = (-0.1, 0.0, 0.0)
    pos[0, m.index("l_wrist")] = (0.1, 0.0, 0.0)
    pos[0, m.index("r_shoulder")] = (0.0, 0.03, -5.0)
    pos[0, m.index("r_elbow")] = (0.0, 0.03, -0.1)
    pos[0, m.index("r_wrist")] = (0.0, 0.03, 0.1)
    for j, x in (("l_knee", -20.0), ("l_ankle", -21.0), ("r_knee", 20.0), ("r_ankle", 21.0)):
        pos[0, m.index(j)] = (x, -10.0, 0.0)
    ov = Overlap(m, T, 0.01, 0.10)
    x = 0.2 * T - 0.1  # the samples' offsets along each forearm: -8, -4, 0, 4, 8 cm
    p = np.maximum(2 * r - np.sqrt(x ** 2 + 0.03 ** 2), 0.0)
    assert np.count_nonzero(p) == 3  # 2r = 6.76 cm: the middle three samples overlap
    per_pair = np.sum(p ** 2) / (2 * 0.01 ** 2)
    assert ov.charge(pos)[0] == pytest.approx(2 * per_pair, rel=1e-12)  # left in right and right in left
    assert per_pair == pytest.approx((2 * (2 * r - 0.05) ** 2 + (2 * r - 0.03) ** 2) / 2e-4)
    # moved 2r + 3 cm apart, they no longer touch
    far = pos.copy()
    far[0, [m.index("r_elbow"), m.index("r_wrist")], 1] = 2 * r + 0.03
    far[0, m.index("r_shoulder"), 1] = 2 * r + 0.03
    assert ov.charge(far)[0] == 0.0


def test_the_search_score_charges_the_overlap_like_coverage_samples():
    # the left arm folded across the face: the search score with the overlap term is lower by exactly the
    # coverage weight times the charge
    m = scaled_human(1.75)
    th = m.zero_pose()
    th[m.dof_index("pelvis.Ty")] = 0.95
    th[m.dof_index("l_shoulder.Rx")] = -2.4  # the upper arm forward and up
    th[m.dof_index("l_shoulder.Ry")] = -0.8  # turned in
    th[m.dof_index("l_elbow.Rx")] = -2.2  # the forearm bent back over the face
    P = np.random.default_rng(0).normal((0.0, 1.2, 0.2), 0.2, (300, 3))
    lik = HalfCylinderLikelihood(m, None, sigma=0.03, tau=0.10, skin="full")
    with_ = SearchScore(m, lik)
    without = SearchScore(m, lik, overlap_sigma=None)
    c = with_.overlap.charge(forward_kinematics(m, th[None]))
    assert c[0] > 50.0  # the forearm inside the head
    w = with_.weight * len(P) / (m.n_bones * len(with_.t))
    np.testing.assert_allclose(without.log_likelihood(th[None], P) - with_.log_likelihood(th[None], P), w * c)
