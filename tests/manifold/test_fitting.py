"""fit_angles: tracking-skeleton angles of recordings, residuals, continuity, input checks."""

from __future__ import annotations

import numpy as np
import pytest

from artrack import fit_angles
from artrack.manifold.fitting import _yxz_angles, root_orientation
from artrack.core.humans import default_motion
from artrack.core.kinematics import axis_angle_matrix, forward_kinematics

from ..conftest import needs_data


def test_default_motion_is_recovered():
    m = default_motion(60)
    fit = fit_angles(m)
    assert fit.theta.shape == m.theta.shape
    assert fit.residual_m < 1e-6
    assert fit.frame_residual_m.shape == (60,) and fit.end_effector_residual_m.shape == (15,)
    assert np.all(fit.model.within_limits(fit.theta, atol=0.0))


def test_root_orientation_kabsch():
    m = default_motion(2)
    sk = m.skeleton
    th = sk.zero_pose()
    th[sk.dof_index("pelvis.Ry")] = 2.5
    th[sk.dof_index("pelvis.Rx")] = 0.2
    th[sk.dof_index("pelvis.Ty")] = 0.9
    got = root_orientation(sk, forward_kinematics(sk, th))
    np.testing.assert_allclose(got[:6], th[:6], atol=1e-9)


def test_yxz_angles_roundtrip():
    a, b, c = 0.7, -0.4, 1.1
    R = axis_angle_matrix([0, 1, 0], np.array(a)) @ axis_angle_matrix([1, 0, 0], np.array(b)) @ \
        axis_angle_matrix([0, 0, 1], np.array(c))
    np.testing.assert_allclose(_yxz_angles(R), (a, b, c), atol=1e-12)


@needs_data
@pytest.mark.parametrize("clip", ["bandai/wave-both-hands_normal_001.bvh", "bandai/punch_normal_001.bvh"])
def test_real_clip_fits_within_two_centimetres(data_dir, clip):
    from artrack.io.bvh import read_bvh

    m = read_bvh(data_dir / clip)
    fit = fit_angles(m)
    assert fit.residual_m < 0.02
    assert fit.frame_residual_m.max() < 0.03
    assert np.all(fit.model.within_limits(fit.theta, atol=0.0))
    # warm starts keep the angles continuous: no frame-to-frame jump of a radian — except a
    # limb's twist, which may turn by ~π where the arm passes through straight (the elbow's
    # +5° hyperextension makes (twist, bend) and (twist + π, −bend) both reachable)
    twist = [i for i, n in enumerate(fit.model.dof_names) if n.endswith("shoulder.Ry") or n.endswith("hip.Ry")]
    rest = np.setdiff1d(np.arange(fit.model.n_dof), twist)
    assert np.abs(np.diff(fit.theta[:, rest], axis=0)).max() < 1.0


def test_bad_input():
    with pytest.raises(TypeError, match="motion must be a Motion"):
        fit_angles(np.zeros((3, 28)))
    with pytest.raises(ValueError, match="max_iter"):
        fit_angles(default_motion(5), max_iter=0)
    with pytest.raises(ValueError, match="n_starts"):
        fit_angles(default_motion(5), n_starts=0)
