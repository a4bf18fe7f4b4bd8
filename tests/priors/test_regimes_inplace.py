"""The moving/standing regime library: what it learns on, how a track picks its regime, its files."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from artrack.core.humans import default_motion
from artrack.errors import ArgumentError, LibraryError
from artrack.priors.library.pooled import DEFAULT_DYNAMICS, PriorLibrary, prepare_training
from artrack.priors.state.limbscale import LimbScalePrior
from artrack.priors.library.per_limb import PerLimbLibrary
from artrack.priors.library.files import default_prior_library, load_prior_library
from artrack.priors.library.regimes import RegimeLibrary, fit_regimes, save_regimes
from artrack.priors.library.speed import in_place_segments

from .test_speed import FT, _blob, _walker


@pytest.fixture(scope="module")
def walker():
    return prepare_training(_walker(), "walker")


@pytest.fixture(scope="module")
def regimes(walker):
    still = prepare_training(default_motion(48), "still")
    return fit_regimes([walker, still], calibrate=False, attribution=["built-in motion"])


def test_fit_regimes_learns_the_standing_library_on_the_still_stretches(regimes):
    prov = regimes.standing.provenance
    assert prov["stretches"][:2] == ["walker[0:14]", "walker[47:60]"]
    assert prov["recordings"] == ["walker", "still"] and prov["regime"].startswith("standing: the stretches")
    assert prov["frames"] == 14 + 13 + sum(s.n_frames for s in in_place_segments(prepare_training(
        default_motion(48), "still")))
    assert regimes.moving.provenance["frames"] == 60 + 48 and regimes.n_clips == 2
    assert regimes.moving.velocity_scope == "legs" and regimes.standing.velocity_scope == "root"
    # the walk's travel is in the moving library only
    assert regimes.moving.variances["random-walk"]["dofs"]["pelvis.Tx"] > \
        10 * regimes.standing.variances["random-walk"]["dofs"]["pelvis.Tx"]
    # walks alone: the standing library falls back to all their frames, and says so
    walks = fit_regimes([prepare_training(_walker(40, 0, 40), "w")], calibrate=False)
    assert walks.standing.provenance["stretches"] == [] and "all frames" in walks.standing.provenance["regime"]
    with pytest.raises(ArgumentError, match="chooses each regime's velocity"):
        fit_regimes([prepare_training(_walker(40, 0, 40), "w")], calibrate=False, velocity="all")


def test_select_and_choose(regimes):
    lib, dyn = regimes.select("standing")
    assert isinstance(lib, PerLimbLibrary) and lib.library is regimes.standing and dyn == "random-walk"
    lib, dyn = regimes.select("moving")
    assert lib is regimes.moving and dyn == DEFAULT_DYNAMICS
    assert regimes.select("moving", "random-walk")[1] == "random-walk"
    with pytest.raises(ArgumentError, match="regime must be one of"):
        regimes.select("sitting")
    model = default_motion(2).skeleton
    body = _blob(np.random.default_rng(2))
    slow = regimes.choose(model, [body + [0.2 * FT * t, 0, 0] for t in range(30)], FT)
    assert slow == {"regime": "standing", "speed_m_s": pytest.approx(0.2, rel=1e-9), "threshold_m_s": 0.3,
                    "window_s": 2.0, "choice": "clouds"}
    assert regimes.choose(model, [body] * 30, FT)["regime"] == "standing"
    assert regimes.choose(model, [body + [0.4 * FT * t, 0, 0] for t in range(30)], FT)["regime"] == "moving"
    unknown = regimes.choose(model, [body], FT)
    assert unknown["regime"] == "moving" and unknown["speed_m_s"] is None
    # a person who stands for a second, then walks, is moving (the 90th percentile of the speeds)
    later = [body] * 30 + [body + [0.04 * t, 0, 0] for t in range(30)]
    assert regimes.choose(model, later, FT)["regime"] == "moving"
    start = dataclasses.replace(regimes, choice="start").choose(model, later, FT)
    assert start["regime"] == "standing" and start["choice"] == "start"
    assert dataclasses.replace(regimes, choice="mixture").choose(model, later, FT) is None
    assert isinstance(regimes.select("standing")[0].make_prior("angular", model), LimbScalePrior)


def test_round_trip_and_bad_files_name_the_file(tmp_path, regimes):
    path = tmp_path / "regimes.json"
    save_regimes(dataclasses.replace(regimes, choice="start"), path)
    back = load_prior_library(path)
    assert isinstance(back, RegimeLibrary) and back.choice == "start" and back.switching == regimes.switching
    assert back.standing.variances == regimes.standing.variances
    assert back.moving.variances == regimes.moving.variances
    assert back.source == f"regimes:{path} (moving and standing, 2 clips)"
    good = json.loads(path.read_text())
    other = dict(good["moving"], dof_names=good["moving"]["dof_names"][:-1])
    cases = {
        "version.json": ({**good, "format_version": 7}, "regimes format version 7"),
        "choice.json": ({**good, "choice": "vote"}, "\"choice\" must be one of clouds, start, mixture"),
        "missing.json": ({k: v for k, v in good.items() if k != "standing"}, r"\(standing regime\)"),
        "skeleton.json": ({**good, "moving": other}, r"\(moving regime\).*another skeleton"),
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
    assert isinstance(lib, RegimeLibrary) and isinstance(lib.standing, PriorLibrary) and lib.choice == "clouds"
    assert lib.source.startswith("regimes:artrack-") and lib.standing.provenance["stretches"]
    assert any("CC BY-NC" in a for a in lib.moving.provenance["attribution"])
