"""The study's verdicts: paired gains over the angular prior with clustered-bootstrap intervals, on constructed
rows whose answer is known; the ablation specs' settings; a tiny real study writing verdicts.json."""

from __future__ import annotations

import json

import numpy as np
import pytest

from artrack.experiments import verdicts as vd



def _rows(spatial_error, clips=8, seeds=3, noise=0.0, seed=1, regime="baseline", pipeline="default"):
    """Angular and projected runs; ``spatial_error(clip, trial, angular_error)`` gives the projected one."""
    rng = np.random.default_rng(seed)
    rows = []
    for c in range(clips):
        for t in range(seeds):
            ang = 0.05 + 0.01 * c + noise * rng.standard_normal()
            spa = spatial_error(c, t, ang) + noise * rng.standard_normal()
            for prior, e in (("angular", ang), ("projected", spa)):
                rows.append({"regime": regime, "pipeline": pipeline, "ablate": None, "clip": f"c{c}", "prior": prior,
                             "particles": 100, "trial": t, "error_m": e, "smoothness_m": e / 10})
    return rows


def _error_row(rows, **kw):
    out = [r for r in vd.prior_verdicts(rows, resamples=kw.pop("resamples", 2000), **kw) if r["metric"] == "error_m"]
    assert len(out) == 1
    return out[0]


def test_a_true_gain_helps_with_an_interval_excluding_zero():
    r = _error_row(_rows(lambda c, t, a: 0.9 * a, noise=0.0005))
    assert r["verdict"] == "helps" and r["ci_low"] > 0
    assert r["gain"] == pytest.approx(0.1, abs=0.01) and r["ci_low"] < 0.1 < r["ci_high"]
    assert set(vd.VERDICT_KEYS) == set(r) and r["clips"] == 8 and r["seeds"] == 3
    assert r["prior"] == "projected" and r["pipeline"] == "default" and r["ablate"] is None


def test_a_true_loss_hurts():
    r = _error_row(_rows(lambda c, t, a: 1.1 * a, noise=0.0005))
    assert r["verdict"] == "hurts" and r["ci_high"] < 0


def test_noise_only_is_no_detectable_difference():
    r = _error_row(_rows(lambda c, t, a: a, noise=0.003))
    assert r["verdict"] == "no detectable difference" and r["ci_low"] < 0 < r["ci_high"]


def test_one_lucky_seed_does_not_help():
    # one run of one clip with a huge gain, the others none
    r = _error_row(_rows(lambda c, t, a: 0.2 * a if (c, t) == (3, 1) else a, noise=0.0002))
    assert r["gain"] > 0.02 and r["verdict"] != "helps" and r["ci_low"] <= 0


def test_a_gain_in_one_clip_only_gives_a_wide_clustered_interval():
    one = _error_row(_rows(lambda c, t, a: 0.3 * a if c == 7 else a, noise=0.0002))
    # the same mean gain spread over every clip: a narrow interval
    spread = _error_row(_rows(lambda c, t, a: (1 - one["gain"]) * a, noise=0.0002))
    assert one["verdict"] != "helps" and one["ci_low"] <= 0
    assert (one["ci_high"] - one["ci_low"]) > 5 * (spread["ci_high"] - spread["ci_low"])


def test_the_interval_is_reproducible_for_a_seed_and_changes_with_it():
    rows = _rows(lambda c, t, a: 0.95 * a, noise=0.002)
    a, b = _error_row(rows, seed=3), _error_row(rows, seed=3)
    c = _error_row(rows, seed=4)
    assert (a["ci_low"], a["ci_high"]) == (b["ci_low"], b["ci_high"])
    assert (a["ci_low"], a["ci_high"]) != (c["ci_low"], c["ci_high"]) and a["gain"] == c["gain"]
    # a cell's interval does not depend on which other cells exist
    more = rows + _rows(lambda c, t, a: a, regime="occluded")
    d = [r for r in vd.prior_verdicts(more, seed=3) if r["regime"] == "baseline" and r["metric"] == "error_m"][0]
    assert (d["ci_low"], d["ci_high"]) == (a["ci_low"], a["ci_high"])


def test_the_gain_is_one_minus_the_geometric_mean_ratio_every_clip_weighted_equally():
    pairs = {"a": (np.array([1.0, 3.0]), np.array([0.5, 3.0])), "b": (np.array([4.0]), np.array([4.0]))}
    g, lo, hi = vd.bootstrap_gain(pairs, resamples=500, rng=np.random.default_rng(0))
    # clip a: mean log ratio (log 0.5 + log 1) / 2; clip b: log 1; the clips' mean, exponentiated
    assert g == pytest.approx(1 - np.exp((np.log(0.5) / 2 + 0.0) / 2))
    assert lo <= g <= hi
    # a clip with large errors weighs no more than one with small errors: scale-free
    big = {"a": (np.array([0.3, 0.3]), np.array([0.6, 0.6])), "b": (np.array([0.03, 0.03]), np.array([0.015, 0.015]))}
    assert vd.bootstrap_gain(big, resamples=10, rng=np.random.default_rng(0))[0] == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="positive"):
        vd.bootstrap_gain({"a": (np.array([0.0]), np.array([1.0]))}, rng=np.random.default_rng(0))
    # a single pair: a gain, no interval, no verdict
    g1, lo1, hi1 = vd.bootstrap_gain({"a": (np.array([2.0]), np.array([1.0]))}, rng=np.random.default_rng(0))
    assert g1 == 0.5 and np.isnan(lo1) and np.isnan(hi1) and vd.verdict(lo1, hi1) == "no detectable difference"


def test_pairs_are_by_clip_and_trial_only_where_both_sides_ran():
    ref = [{"clip": "a", "trial": 0, "error_m": 1.0}, {"clip": "a", "trial": 1, "error_m": 2.0}]
    new = [{"clip": "a", "trial": 1, "error_m": 1.5}, {"clip": "b", "trial": 0, "error_m": 9.0}]
    p = vd.pairs_by_clip(ref, new, "error_m")
    assert list(p) == ["a"] and p["a"][0].tolist() == [2.0] and p["a"][1].tolist() == [1.5]


def test_ablation_rows_say_what_a_part_buys():
    full = _rows(lambda c, t, a: a, noise=0.0003)
    off = [{**r, "ablate": "recovery", "error_m": 1.3 * r["error_m"]} for r in full]
    rows = vd.ablation_verdicts(full + off)
    err = [r for r in rows if r["metric"] == "error_m"]
    assert {r["prior"] for r in err} == {"angular", "projected"} and all(r["ablate"] == "recovery" for r in err)
    for r in err:
        assert r["gain"] == pytest.approx(1 - 1 / 1.3) and r["verdict"] == "helps"
    doc = vd.verdicts_document(full + off)
    assert doc["interval"]["resamples"] == vd.BOOTSTRAP and doc["ablations"] and doc["verdicts"]


# ----------------------------------------------------------------------------- the ablation specs
def test_the_ablation_specs_switch_off_exactly_their_part(tmp_path):
    from artrack.experiments import fair
    from artrack.experiments import sweep as sw
    from artrack.tracking.config import TrackConfig

    a, b = tmp_path / "a.bvh", tmp_path / "b.bvh"
    a.write_text("A"), b.write_text("B")
    base = sw.SweepSpec(clips=(str(a), str(b)), protocol="fair", particles=(100,))
    full = sw.SweepSpec(clips=(str(a), str(b)), protocol="fair", particles=(100,), pipeline="default")
    default = TrackConfig()
    assert full.track_config("tangent", 100) == TrackConfig(prior="tangent", particles=100)
    want = {"recovery": {"recovery": False}, "layers": {"layers": 1}, "trunk": {"trunk": "off"},
            "head": {"head": "joint"}, "velocity": {"dynamics": "random-walk"}, "regimes": {}}
    fields = [f for f in vars(default)]
    for part, changed in want.items():
        spec = sw.SweepSpec(clips=(str(a), str(b)), protocol="fair", particles=(100,), pipeline="default",
                            ablate=part)
        cfg = spec.track_config("projected", 100)
        diff = {f: getattr(cfg, f) for f in fields if getattr(cfg, f) != getattr(default, f) and
                f not in ("particles", "prior")}  # the run's prior and count are the grid's
        assert diff == changed, part
        assert fair.library_kind(spec) == ("pooled" if part == "regimes" else "regimes")
        assert spec.fingerprint()["ablate"] == part and spec.fingerprint()["pipeline"] == "default"
    assert fair.library_kind(base) == "pooled" and fair.library_kind(full) == "regimes"
    # the paper pipeline's fingerprint has no new keys; its config is the paper's
    assert "pipeline" not in base.fingerprint() and "ablate" not in base.fingerprint()
    assert base.track_config("projected", 100).is_paper
    with pytest.raises(ValueError, match="ablation"):
        sw.SweepSpec(clips=(str(a),), protocol="fair", ablate="recovery")
    with pytest.raises(ValueError, match="fair"):
        sw.SweepSpec(clips=(str(a),), pipeline="default")
    with pytest.raises(ValueError, match="ablate"):
        sw.SweepSpec(clips=(str(a),), protocol="fair", pipeline="default", ablate="everything")


def test_study_specs_layout(tmp_path):
    from artrack.experiments import study as st
    from artrack.experiments import sweep as sw

    a, b = tmp_path / "a.bvh", tmp_path / "b.bvh"
    a.write_text("A"), b.write_text("B")
    base = sw.SweepSpec(clips=(str(a), str(b)), protocol="fair", particles=(100, 250))
    specs = st.study_specs(base, ("baseline", "15hz"), ("paper", "default"), ("recovery", "layers"), (100,))
    assert list(specs) == ["paper/baseline", "paper/15hz", "default/baseline", "default/15hz",
                           "default-no-recovery/baseline", "default-no-layers/baseline"]
    assert specs["default/15hz"].frame_step == 2 and specs["default/15hz"].pipeline == "default"
    assert specs["default-no-layers/baseline"].particles == (100,) and specs["paper/baseline"].particles == (100, 250)
    assert [st.arm_of(p) for p in specs][-1] == ("baseline", "default", "layers")
    assert st.parse_ablations("all") == sw.spec.ABLATIONS and st.parse_ablations(None) == ()
    assert st.parse_pipelines(None) == ("paper", "default")
    with pytest.raises(ValueError, match="unknown ablation"):
        st.parse_ablations("recovery,wings")


# ----------------------------------------------------------------------------- a tiny real study
def test_a_tiny_real_study_writes_verdicts_json(tmp_path, data_dir):
    from typer.testing import CliRunner

    from artrack.cli import app

    clips = [str(data_dir / "bandai" / n) for n in ("wave-left-hand_normal_001.bvh", "punch_normal_001.bvh")]
    out = tmp_path / "study"
    res = CliRunner().invoke(app, ["study", *clips, "-o", str(out), "--conditions", "baseline", "--trials", "2",
                                   "-t", "4", "-n", "10", "--pipeline", "paper,default", "--ablate", "recovery",
                                   "--workers", "2", "-q"])
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "verdicts.json").read_text())
    assert doc["verdicts"] and doc["ablations"]
    for r in doc["verdicts"] + doc["ablations"]:
        assert set(vd.VERDICT_KEYS) <= set(r) and r["clips"] == 2 and r["seeds"] == 2
        assert r["verdict"] in ("helps", "hurts", "no detectable difference")
        if r["verdict"] == "helps":
            assert r["ci_low"] > 0
        if r["verdict"] == "hurts":
            assert r["ci_high"] < 0
    assert {(r["pipeline"], r["ablate"]) for r in doc["verdicts"]} == {("paper", None), ("default", None),
                                                                      ("default", "recovery")}
    assert {r["prior"] for r in doc["verdicts"]} == {"projected", "tangent"}
    for arm in ("paper/baseline", "default/baseline", "default-no-recovery/baseline"):
        assert (out / arm / "sweep.json").is_file()
    assert (out / "default" / "baseline" / "punch_normal_001" / "fair-regimes.json").is_file()
    text = (out / "study.md").read_text()
    assert "## When do the spatial priors help?" in text and "95 % CI" in text and "Wall time" in text
    assert "## What each part of the default pipeline buys" in text
    runs = json.loads(next((out / "default" / "baseline" / "runs").glob("*.json")).read_text())
    assert runs["pipeline"] == "default" and runs["ablate"] is None
