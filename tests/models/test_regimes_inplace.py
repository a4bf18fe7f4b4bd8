"""The in-place/moving regime library: what it learns on, how a track picks its regime, its files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from artrack.core.humans import default_motion
from artrack.errors import ArgumentError, LibraryError
from artrack.models.priors.library import DEFAULT_DYNAMICS, PriorLibrary, prepare_training
from artrack.models.priors.limbscale import LimbScalePrior, PerLimbLibrary
from artrack.models.priors.mixture import default_prior_library, load_prior_library
from artrack.models.priors.regimes import RegimeLibrary, fit_regimes, save_regimes
from artrack.models.priors.speed import in_place_segments

from .test_speed import FT, _blob, _walker


@pytest.fixture(scope="module")
def walker():
    return prepare_training(_walker(), "walker")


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
