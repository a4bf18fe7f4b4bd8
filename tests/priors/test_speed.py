"""How fast a person travels: in-place stretches of a recording, the speed of a cloud sequence."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack.core.humans import default_motion
from artrack.core.motion import Motion
from artrack.errors import ArgumentError
from artrack.priors.library.pooled import prepare_training
from artrack.priors.library.speed import _windowed_speed, cloud_speed, in_place_segments, root_speeds

FT = 1.0 / 30.0


def _walker(T=60, start=20, stop=40, speed=1.0):
    """The built-in motion with its root held still, then moving along x at ``speed`` m/s, then still."""
    m = default_motion(T)
    th = m.theta.copy()
    t = np.arange(T)
    th[:, 0] = speed * FT * (np.clip(t, start, stop) - start)
    th[:, 2] = 0.0
    return Motion(m.skeleton, th, m.frame_time)


@pytest.fixture(scope="module")
def walker():
    return prepare_training(_walker(), "walker")


def test_windowed_speed_of_a_steady_track_is_its_speed():
    xz = np.stack([0.7 * FT * np.arange(50), -0.2 * FT * np.arange(50)], axis=1)
    assert np.allclose(_windowed_speed(xz, FT, 1.0), np.hypot(0.7, 0.2), rtol=1e-12)
    assert _windowed_speed(xz[:1], FT, 1.0).tolist() == [0.0]


def test_in_place_segments_are_the_still_stretches(walker):
    # the pelvis is the root: its windowed speed (15 frames either side) is the share of the window
    # spent moving, in m/s: (t - 5) / (t + 15) < 0.3 up to t = 13; (55 - t) / (74 - t) < 0.3 from t = 47
    v = root_speeds(walker)
    assert v[0] == 0.0 and v[59] == 0.0 and np.isclose(v[30], 20 / 30)
    segs = in_place_segments(walker)
    assert [s.name for s in segs] == ["walker[0:14]", "walker[47:60]"]
    assert segs[0].theta.shape == (14, walker.theta.shape[1]) and segs[1].truth.shape[0] == 13
    assert np.array_equal(segs[1].theta, walker.theta[47:60])
    assert in_place_segments(walker, speed=1.0)[0].n_frames == 60  # nothing is that fast
    with pytest.raises(ArgumentError, match="speed and window must be positive"):
        in_place_segments(walker, speed=0.0)


def _blob(rng, K=200):
    return rng.normal(size=(K, 3)) * [0.15, 0.5, 0.1] + [0.0, 1.0, 0.0]


def test_cloud_speed_from_the_points_alone():
    rng = np.random.default_rng(0)
    body = _blob(rng)
    walking = [body + [0.8 * FT * t, 0.0, 0.0] for t in range(40)]
    assert np.isclose(cloud_speed(walking, FT), 0.8, rtol=1e-9)
    # a standing person whose points change every frame (an arm, sensor noise): no travel
    standing = [_blob(rng) * [1, 1, 1] for _ in range(40)]
    assert cloud_speed(standing, FT) < 0.1
    # empty frames and NaN points are skipped; the track is interpolated across the gap
    gappy = [c if t % 5 else np.zeros((0, 3)) for t, c in enumerate(walking)]
    gappy[3] = np.vstack([gappy[3], [[np.nan, 0.0, 0.0]]])
    assert np.isclose(cloud_speed(gappy, FT), 0.8, rtol=1e-9)
    assert np.isnan(cloud_speed([body], FT)) and np.isnan(cloud_speed([np.zeros((0, 3))] * 5, FT))
    with pytest.raises(ArgumentError, match="frame_time"):
        cloud_speed(walking, 0.0)


@settings(max_examples=30, deadline=None)
@given(speed=st.floats(0.0, 3.0), angle=st.floats(0.0, 2 * np.pi), height=st.floats(-2.0, 2.0))
def test_cloud_speed_ignores_height_and_heading(speed, angle, height):
    """Property: a rigid blob translating horizontally at v has speed v in any direction, at any height."""
    body = _blob(np.random.default_rng(1), 50)
    d = np.array([np.cos(angle), 0.0, np.sin(angle)]) * speed * FT
    clouds = [body + t * d + [0.0, height, 0.0] for t in range(31)]
    assert np.isclose(cloud_speed(clouds, FT), speed, rtol=1e-7, atol=1e-9)
