"""The skin's head beyond the recorded head point (likelihood.head_extension, measure_head_extension)."""

import numpy as np
import pytest

from artrack.core.humans import default_human
from artrack.core.kinematics import forward_kinematics
from artrack.errors import ArgumentError
from artrack.observation.likelihood import (MAX_HEAD_EXTENSION, HalfCylinderLikelihood, head_bones,
                                       measure_head_extension, skin_fit, skin_segments)

SK = default_human()
POSE = forward_kinematics(SK, SK.clip(np.zeros(SK.n_dof)))
POSE = np.asarray(POSE).reshape(SK.n_joints, 3)
HB = int(head_bones(SK)[0])
NECK, HEAD = (int(i) for i in SK.bones[HB])
U = (POSE[HEAD] - POSE[NECK]) / np.linalg.norm(POSE[HEAD] - POSE[NECK])
R_HEAD = float(SK.radii[HB])


def _side(u):
    """A unit vector perpendicular to ``u``."""
    w = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 0.0, 1.0])
    return w / np.linalg.norm(w)


def test_the_head_bone_is_the_one_ending_at_the_head_point():
    assert head_bones(SK).tolist() == [HB]
    assert SK.joint_names[HEAD] == "head" and not SK.children[HEAD]


def test_segments_prolong_only_the_head_bone_exactly():
    a0, e0 = skin_segments(SK, POSE, 0.0)
    assert np.array_equal(a0[0], POSE[SK.bones[:, 0]]) and np.array_equal(e0[0], POSE[SK.bones[:, 1]])
    a, e = skin_segments(SK, POSE, 0.12)
    assert np.array_equal(a, a0)
    others = np.arange(SK.n_bones) != HB
    assert np.array_equal(e[:, others], e0[:, others])
    np.testing.assert_allclose(e[0, HB], POSE[HEAD] + 0.12 * U, atol=1e-15)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_a_point_on_the_prolonged_wall_is_explained(backend):
    # a point 6 cm beyond the head point, on the head cylinder's wall facing the camera: the joint's skin
    # ends at the head point (distance 6 cm, the end disk), the prolonged skin passes through it (0)
    side = _side(U)
    camera = POSE[HEAD] + 5.0 * side
    point = (POSE[HEAD] + 0.06 * U + R_HEAD * side)[None]
    sigma, tau = 0.1, 0.25
    for ext, dist in ((0.0, 0.06), (0.12, 0.0)):
        lik = HalfCylinderLikelihood(SK, camera, sigma=sigma, tau=tau, backend=backend, head_extension=ext)
        ll = lik.log_likelihood_positions(POSE[None], point)[0]
        # no other bone is nearer than the head's own skin for this point
        a, e = skin_segments(SK, POSE, ext)
        from artrack.observation.likelihood import skin_distance_squared
        d_all = np.sqrt(skin_distance_squared(a, e, SK.radii, point, camera)[0, 0])
        assert d_all == pytest.approx(dist, abs=1e-9)
        assert ll == pytest.approx(-min(dist, tau) ** 2 / (2 * sigma ** 2), abs=1e-9)


def test_measure_is_the_quantile_of_the_skull_above_the_head_point():
    side = _side(U)
    s = np.linspace(0.005, 0.13, 40)
    skull = POSE[HEAD] + s[:, None] * U + 0.8 * R_HEAD * side
    # points the measure must ignore: below the head point, far off the axis (a raised hand), too far out
    below = POSE[HEAD] - 0.05 * U + 0.5 * R_HEAD * side
    hand = POSE[HEAD] + 0.2 * U + 3.0 * R_HEAD * side
    far = POSE[HEAD] + (MAX_HEAD_EXTENSION + 0.1) * U
    cloud = np.vstack([skull, below, hand, far])
    assert measure_head_extension(SK, POSE, cloud) == pytest.approx(float(np.quantile(s, 0.95)), abs=1e-12)
    assert measure_head_extension(SK, POSE, cloud, quantile=1.0) == pytest.approx(0.13, abs=1e-12)


def test_measure_gives_none_without_enough_skull():
    side = _side(U)
    few = POSE[HEAD] + np.linspace(0.01, 0.1, 5)[:, None] * U + 0.5 * R_HEAD * side
    assert measure_head_extension(SK, POSE, few) is None
    assert measure_head_extension(SK, POSE, np.zeros((0, 3))) is None
    with pytest.raises(ArgumentError, match="positions"):
        measure_head_extension(SK, POSE[:3], few)


def test_skin_fit_uses_the_same_skin():
    side = _side(U)
    camera = POSE[HEAD] + 5.0 * side
    point = (POSE[HEAD] + 0.06 * U + R_HEAD * side)[None]
    share0, dist0 = skin_fit(SK, POSE[None], [point], camera)
    share1, dist1 = skin_fit(SK, POSE[None], [point], camera, head_extension=0.12)
    assert dist0[0] == pytest.approx(0.06, abs=1e-9) and share0[0] == 0.0
    assert dist1[0] == pytest.approx(0.0, abs=1e-9) and share1[0] == 1.0


@pytest.mark.parametrize("bad", [-0.01, MAX_HEAD_EXTENSION + 0.01, float("nan")])
def test_bad_extensions_are_refused(bad):
    with pytest.raises(ArgumentError, match="head_extension"):
        HalfCylinderLikelihood(SK, np.zeros(3), head_extension=bad)


def test_a_wrong_type_is_a_type_error():
    with pytest.raises(TypeError):
        HalfCylinderLikelihood(SK, np.zeros(3), head_extension=True)
    with pytest.raises(TypeError):
        skin_segments(SK, POSE, "0.1")
