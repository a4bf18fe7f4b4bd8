"""The paired comparison of two kinds of run, seed by seed (experiments/stats.py: paired_comparison)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import t as student_t

from artrack.errors import ArgumentError
from artrack.experiments.generalise import paired_verdicts
from artrack.experiments.stats import paired_comparison


def _rows(a_values, b_values, clip="walk", prior="projected", n=50, a="calibrated", b="uncalibrated"):
    rows = [{"clip": clip, "prior": prior, "particles": n, "seed": s, "source": a, "error_m": v}
            for s, v in enumerate(a_values)]
    return rows + [{"clip": clip, "prior": prior, "particles": n, "seed": s, "source": b, "error_m": v}
                   for s, v in enumerate(b_values)]


def test_a_difference_in_every_seed_beyond_its_spread_is_worse():
    b = [0.05, 0.07, 0.06]
    (cell,) = paired_comparison(_rows([0.06, 0.09, 0.09], b), "calibrated", "uncalibrated")
    assert cell["seeds"] == 3 and cell["a_better"] == 0
    assert cell["difference"] == pytest.approx(0.02)
    se = np.std([0.01, 0.02, 0.03], ddof=1) / np.sqrt(3)
    assert cell["se"] == pytest.approx(se)
    assert cell["p_worse"] == pytest.approx(student_t.sf(0.02 / se, 2))  # 0.037
    assert cell["p_worse"] == pytest.approx(0.0370, abs=1e-4)
    assert cell["verdict"] == "worse"
    assert cell["mean_a"] == pytest.approx(0.08) and cell["mean_b"] == pytest.approx(0.06)


def test_differences_of_either_sign_are_within_noise():
    (cell,) = paired_comparison(_rows([0.06, 0.05, 0.07, 0.05], [0.05, 0.06, 0.06, 0.06]), "calibrated",
                                "uncalibrated")
    assert cell["verdict"] == "within noise" and cell["a_better"] == 2
    assert cell["difference"] == pytest.approx(0.0)


def test_the_same_gain_in_every_seed_is_better_and_one_seed_is_not_judged():
    (cell,) = paired_comparison(_rows([0.04, 0.05], [0.05, 0.06]), "calibrated", "uncalibrated")
    assert cell["se"] == pytest.approx(0.0, abs=1e-15) and cell["p_better"] == 0.0 and cell["verdict"] == "better"
    (one,) = paired_comparison(_rows([0.09], [0.05]), "calibrated", "uncalibrated")
    assert one["verdict"] == "one seed" and np.isnan(one["se"]) and one["seeds"] == 1


def test_cells_are_per_clip_prior_and_particles_and_unpaired_runs_are_left_out():
    rows = _rows([0.06, 0.09], [0.05, 0.07]) + _rows([0.03], [0.04, 0.05], n=250) + _rows([0.02], [], clip="bow")
    rows.append({"clip": "walk", "prior": "projected", "particles": 50, "seed": 0, "source": "other",
                 "error_m": 9.0})
    cells = {(c["clip"], c["particles"]): c for c in paired_comparison(rows, "calibrated", "uncalibrated")}
    assert set(cells) == {("walk", 50), ("walk", 250)}  # bow has no uncalibrated run; "other" is ignored
    assert cells[("walk", 250)]["seeds"] == 1 and cells[("walk", 250)]["difference"] == pytest.approx(-0.01)


@pytest.mark.parametrize("kw, word", [({"alpha": 0.0}, "alpha"), ({"alpha": 1.5}, "alpha"),
                                      ({"b": "calibrated"}, "twice")])
def test_impossible_arguments_name_what_is_wrong(kw, word):
    args = {"a": "calibrated", "b": "uncalibrated", **kw}
    with pytest.raises(ArgumentError, match=word):
        paired_comparison(_rows([0.1], [0.1]), args.pop("a"), args.pop("b"), **args)


def test_two_runs_of_one_kind_and_seed_or_a_row_without_seed_are_errors():
    rows = _rows([0.1], [0.1]) + _rows([0.2], [])
    with pytest.raises(ArgumentError, match="seed 0"):
        paired_comparison(rows, "calibrated", "uncalibrated")
    bad = _rows([0.1], [0.1])
    del bad[0]["seed"]
    with pytest.raises(ArgumentError, match="without a seed"):
        paired_comparison(bad, "calibrated", "uncalibrated")


@settings(max_examples=40, deadline=None)
@given(a=st.lists(st.floats(0.01, 0.5), min_size=2, max_size=6),
       shift=st.lists(st.floats(-0.1, 0.1), min_size=6, max_size=6))
def test_swapping_the_kinds_mirrors_the_verdict(a, shift):
    b = [x + s for x, s in zip(a, shift)]
    (ab,) = paired_comparison(_rows(a, b), "calibrated", "uncalibrated")
    (ba,) = paired_comparison(_rows(b, a, a="uncalibrated", b="calibrated"), "uncalibrated", "calibrated")
    assert ba["difference"] == pytest.approx(-ab["difference"], abs=1e-12)
    assert ba["p_worse"] == pytest.approx(ab["p_better"], abs=1e-9)
    mirror = {"worse": "better", "better": "worse"}
    assert ba["verdict"] == mirror.get(ab["verdict"], ab["verdict"])
    assert 0.0 <= ab["p_worse"] <= 1.0 and ab["p_worse"] + ab["p_better"] == pytest.approx(1.0, abs=1e-9) \
        or ab["se"] == 0.0


def test_each_study_pairs_its_own_kinds():
    cal = paired_verdicts("calibration", _rows([0.06, 0.09, 0.09], [0.05, 0.07, 0.06]))
    assert [(c["a"], c["b"], c["verdict"]) for c in cal] == [("calibrated", "uncalibrated", "worse")]
    loo = paired_verdicts("loo", _rows([0.03, 0.04], [0.05, 0.06], a="regimes", b="clip"))
    assert [(c["a"], c["b"], c["verdict"]) for c in loo] == [("regimes", "clip", "better")]
    dyn = [{**r, "dynamics": r.pop("source")} for r in _rows([0.1, 0.2], [0.3, 0.1], a="constant-velocity",
                                                            b="random-walk")]
    assert [c["verdict"] for c in paired_verdicts("dynamics", dyn)] == ["within noise"]
    assert paired_verdicts("seeds", cal) == []
    with pytest.raises(ArgumentError, match="study must be"):
        paired_verdicts("best", [])
