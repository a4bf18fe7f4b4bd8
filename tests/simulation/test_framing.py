"""The simulated camera stands where it films the whole path; frames outside the view are reported."""

from __future__ import annotations

import numpy as np

from artrack.core.humans import default_motion
from artrack.core.kinematics import forward_kinematics
from artrack.simulation.framing import frame_path, visible_fraction
from artrack.simulation.sensor import StereoCamera


def _walk(length: float):
    m = default_motion(60)
    P = forward_kinematics(m.skeleton, m.theta)
    P = P + np.linspace(0, length, len(P))[:, None, None] * np.array([1.0, 0.0, 0.0])
    return P, m.skeleton.joint_names


def test_standing_subject_keeps_the_front_camera():
    P, names = _walk(0.0)
    cam, where = frame_path(P, names)
    front = StereoCamera.looking_at(P, names)
    assert where["mode"] == "front"
    np.testing.assert_array_equal(cam.position, front.position)
    np.testing.assert_array_equal(cam.rotation, front.rotation)


def test_long_walk_is_filmed_from_the_side():
    P, names = _walk(8.0)
    front = StereoCamera.looking_at(P, names)
    assert visible_fraction(front, P).min() < 1.0  # the front camera loses the subject
    cam, where = frame_path(P, names)
    assert where["mode"] == "side" and where["distance_m"] > 6.0
    assert visible_fraction(cam, P).min() == 1.0
    # looking across the path (x), not along it
    assert abs(cam.rotation[:, 2] @ np.array([1.0, 0.0, 0.0])) < 0.05


def test_visible_fraction_counts_points_outside():
    cam = StereoCamera()
    inside = np.array([[0.0, 1.2, 0.0]])
    behind = np.array([[0.0, 1.2, 5.0]])
    frames = np.stack([np.vstack([inside, inside]), np.vstack([inside, behind])])
    np.testing.assert_allclose(visible_fraction(cam, frames), [1.0, 0.5])
