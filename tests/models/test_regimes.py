"""Motion regimes: in-place stretches, the speed of a cloud sequence, the regime library and its files."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack.core.humans import default_motion
from artrack.core.motion import Motion
from artrack.errors import ArgumentError, LibraryError
from artrack.models.priors.library import DEFAULT_DYNAMICS, PriorLibrary, prepare_training
from artrack.models.priors.limbscale import LimbScalePrior, PerLimbLibrary
from artrack.models.priors.mixture import default_prior_library, load_prior_library
from artrack.models.priors.regimes import (RegimeLibrary, _windowed_speed, cloud_speed, fit_regimes,
                                           in_place_segments, root_speeds, save_regimes)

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


@pytest.fixture(scope="module")
def regimes(walker):
    still = prepare_training(default_motion(48), "still")
    return fit_regimes([walker, still], calibrate=False, attribution=["built-in motion"])


def test_fit_regimes_learns_the_in_place_library_on_the_still_stretches(regimes):
    prov = regimes.in_place.provenance
    assert prov["stretches"][:2] == ["walker[0:14]", "walker[47:60]"]
    assert prov["frames"] == 14 + 13 + sum(s.n_frames for s in in_place_segments(prepare_training(
        default_motion(48), "still")))
    assert regimes.moving.provenance["frames"] == 60 + 48
    # the walk's travel is in the moving library only
    assert regimes.moving.variances["random-walk"]["dofs"]["pelvis.Tx"] > \
        10 * regimes.in_place.variances["random-walk"]["dofs"]["pelvis.Tx"]
    with pytest.raises(ArgumentError, match="no recording has a stretch"):
        fit_regimes([prepare_training(_walker(40, 0, 40), "w")], calibrate=False)


def test_select_and_regime_of(regimes):
    lib, dyn = regimes.select("in-place")
    assert isinstance(lib, PerLimbLibrary) and lib.library is regimes.in_place and dyn == "random-walk"
    lib, dyn = regimes.select("moving")
    assert lib is regimes.moving and dyn == DEFAULT_DYNAMICS
    assert regimes.select("moving", "random-walk")[1] == "random-walk"
    with pytest.raises(ArgumentError, match="regime must be one of"):
        regimes.select("sitting")
    body = _blob(np.random.default_rng(2))
    slow = regimes.regime_of([body + [0.2 * FT * t, 0, 0] for t in range(30)], FT)
    assert slow == {"regime": "in-place", "speed_m_s": pytest.approx(0.2, rel=1e-9), "threshold_m_s": 0.3,
                    "window_s": 1.0}
    assert regimes.regime_of([body] * 30, FT)["regime"] == "in-place"
    assert regimes.regime_of([body + [0.4 * FT * t, 0, 0] for t in range(30)], FT)["regime"] == "moving"
    unknown = regimes.regime_of([body], FT)
    assert unknown["regime"] == "moving" and unknown["speed_m_s"] is None
    assert isinstance(regimes.make_prior("angular", default_motion(2).skeleton, regime="in-place"), LimbScalePrior)


def test_round_trip_and_bad_files_name_the_file(tmp_path, regimes):
    path = tmp_path / "regimes.json"
    save_regimes(regimes, path)
    back = load_prior_library(path)
    assert isinstance(back, RegimeLibrary) and back.speed == regimes.speed and back.window == regimes.window
    assert back.in_place.variances == regimes.in_place.variances
    assert back.moving.variances == regimes.moving.variances
    assert back.source == f"regimes:{path} (2 clips)"
    good = json.loads(path.read_text())
    other = dict(good["moving"], dof_names=good["moving"]["dof_names"][:-1])
    cases = {
        "version.json": ({**good, "format_version": 7}, "regimes format version 7"),
        "speed.json": ({**good, "speed": -1}, "'speed' must be a positive number"),
        "missing.json": ({k: v for k, v in good.items() if k != "in_place"}, "missing the 'in_place' library"),
        "skeleton.json": ({**good, "moving": other}, r"\(moving\).*another skeleton"),
    }
    for name, (d, message) in cases.items():
        p = tmp_path / name
        p.write_text(json.dumps(d))
        with pytest.raises(LibraryError, match=f"{name}.*{message}"):
            load_prior_library(p)
    with pytest.raises(LibraryError, match="none of"):
        (tmp_path / "x.json").write_text(json.dumps({"format": "something"}))
        load_prior_library(tmp_path / "x.json")


def test_the_bundled_regimes_load():
    lib = default_prior_library("regimes")
    assert isinstance(lib, RegimeLibrary) and isinstance(lib.in_place, PriorLibrary)
    assert lib.source.startswith("regimes:artrack-") and lib.in_place.provenance["stretches"]
    assert any("CC BY-NC" in a for a in lib.moving.provenance["attribution"])
