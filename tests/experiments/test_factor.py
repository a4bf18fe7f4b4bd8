"""The calibration's global factor chosen by leave-one-clip-out tracking error (experiments/factor.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from artrack.core.humans import default_motion
from artrack.core.motion import Motion
from artrack.errors import ArgumentError
from artrack.experiments.factor import best_factor, choose_factor_by_tracking
from artrack.priors.library.pooled import fit_library, prepare_training


def test_best_factor_is_the_lowest_mean_log_error():
    errors = {0.8: [0.10, 0.40], 1.0: [0.20, 0.15], 1.5: [0.05, 0.90]}
    # mean logs: 0.8 -> log(0.04)/2, 1.0 -> log(0.03)/2, 1.5 -> log(0.045)/2
    assert best_factor(errors) == 1.0
    # scale-free: halving a 1 cm clip's error counts as much as halving a 30 cm clip's (the arithmetic
    # mean, 15.5 against 12.5 cm, would pick 1.25)
    assert best_factor({0.8: [0.01, 0.30], 1.25: [0.05, 0.20]}) == 0.8


def test_ties_go_to_moment_matching():
    assert best_factor({0.8: [0.1], 1.0: [0.1], 1.25: [0.1]}) == 1.0
    assert best_factor({0.6: [0.1], 1.5: [0.1]}) == 1.5  # |log 1.5| < |log 0.6|


def test_bad_errors():
    with pytest.raises(ArgumentError, match="no factors"):
        best_factor({})
    with pytest.raises(ArgumentError, match="factor 1.0"):
        best_factor({1.0: [0.1, float("nan")]})
    with pytest.raises(ArgumentError, match="factor 0.8"):
        best_factor({0.8: []})


@settings(max_examples=50, deadline=None)
@given(st.lists(st.lists(st.floats(1e-3, 1.0), min_size=4, max_size=4), min_size=1, max_size=5),
       st.lists(st.floats(0.1, 10.0), min_size=5, max_size=5))
def test_choice_is_invariant_to_each_clips_scale(rows, scales):
    """Multiplying one clip's errors at every factor by a constant (a harder clip) changes no choice."""
    factors = (0.6, 1.0, 1.25, 2.0)
    errors = {g: [r[i] for r in rows] for i, g in enumerate(factors)}
    scaled = {g: [e * scales[k] for k, e in enumerate(v)] for g, v in errors.items()}
    a, b = best_factor(errors), best_factor(scaled)
    mean = {g: np.mean(np.log(v)) for g, v in errors.items()}
    assert a == b or abs(mean[a] - mean[b]) < 1e-9


def _training():
    a = prepare_training(default_motion(30), "a")
    m = default_motion(30)
    th = m.theta.copy()
    th[:, 0] += 1.0
    mb = Motion(m.skeleton, th, m.frame_time)
    return {"a": a, "b": prepare_training(mb, "b")}, {"a": default_motion(30), "b": mb}


def test_choose_factor_by_tracking_records_its_criterion():
    training, paths = _training()
    lib = fit_library(list(training.values()), calibrate=False)
    lib = replace(lib, calibration={"angular": {"constant-velocity": {"factor": 0.8, "points": {}}}})
    out = choose_factor_by_tracking(lib, training, paths, priors=("angular",), factors=(0.8, 1.5), particles=8,
                                    frames=4)
    cal = out.calibration["angular"]["constant-velocity"]
    assert set(cal["tracking_log_error"]) == {"0.8", "1.5"}
    assert cal["factor"] == float(min(cal["tracking_log_error"], key=cal["tracking_log_error"].get))
    assert "leave-one-clip-out" in cal["criterion"]
    assert lib.calibration["angular"]["constant-velocity"]["factor"] == 0.8  # the input is not changed
    again = choose_factor_by_tracking(lib, training, paths, priors=("angular",), factors=(0.8, 1.5), particles=8,
                                      frames=4)
    assert again.calibration == out.calibration  # deterministic: seeded
    # judged under the user's filter by default (the one a library serves), or the one given
    assert "3 layer(s), the recovery, rays auto" in cal["criterion"]
    from artrack.tracking.config import TrackConfig

    paper = choose_factor_by_tracking(lib, training, paths, priors=("angular",), factors=(0.8, 1.5), particles=8,
                                      frames=4, config=TrackConfig.paper())
    assert "filter: 1 layer(s), rays auto" in paper.calibration["angular"]["constant-velocity"]["criterion"]


def test_choose_factor_needs_two_clips_and_a_calibration():
    training, paths = _training()
    lib = fit_library(list(training.values()), calibrate=False)
    with pytest.raises(ArgumentError, match="two training clips"):
        choose_factor_by_tracking(lib, {"a": training["a"]}, paths)
    with pytest.raises(ArgumentError, match="no calibration for angular"):
        choose_factor_by_tracking(lib, training, paths, priors=("angular",))


def test_factor_without_ignores_the_held_out_clip():
    from artrack.experiments.factor import factor_without

    table = {"projected": {"constant-velocity": {0.8: {"a": 0.01, "b": 0.10, "c": 0.10},
                                                 1.25: {"a": 0.50, "b": 0.05, "c": 0.05}}}}
    # with a: its 1 cm at 0.8 outweighs (log) the others' halving at 1.25; without a, 1.25
    assert factor_without(table, "nobody", "projected", "constant-velocity") == 0.8
    assert factor_without(table, "a", "projected", "constant-velocity") == 1.25
    assert factor_without(table, "b", "projected", "constant-velocity") == 0.8


def test_factor_table_tracks_each_clip_with_its_own_library():
    from artrack.experiments.factor import factor_table
    from artrack.tracking.clip import prepare_clip

    training, paths = _training()
    cal = {"angular": {"constant-velocity": {"factor": 1.0, "points": {}}}}
    libs = {k: replace(fit_library([c for n, c in training.items() if n != k], calibrate=False), calibration=cal)
            for k in training}
    clips = {k: prepare_clip(paths[k], 4) for k in training}
    table = factor_table(libs, clips, priors=("angular",), factors=(0.8, 1.5), particles=8)
    per = table["angular"]["constant-velocity"]
    assert set(per) == {0.8, 1.5} and all(set(row) == {"a", "b"} for row in per.values())
    assert all(np.isfinite(e) and e > 0 for row in per.values() for e in row.values())
    assert libs["a"].calibration["angular"]["constant-velocity"]["factor"] == 1.0  # not changed in place
