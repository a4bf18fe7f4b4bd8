"""``artrack study``: a small study runs end to end on two workers, writes study.md, and resumes."""

from __future__ import annotations

import dataclasses
import json

import pytest

from artrack.experiments import study as st
from artrack.experiments import sweep as sw
from artrack.tracking.clip import prepare_clip
from artrack.experiments.sweep import execute as sw_execute
from artrack.experiments.sweep.spec import clip_name


@pytest.fixture(scope="module")
def tiny():
    return prepare_clip(None, 5, points=60)


def test_parse_regimes():
    assert st.parse_regimes(None) == tuple(st.REGIMES)
    assert st.parse_regimes("15hz, baseline,15hz") == ("15hz", "baseline")
    with pytest.raises(ValueError, match="unknown regime"):
        st.parse_regimes("baseline,underwater")


def _two_clips(tmp_path, monkeypatch, tiny) -> list:
    """Two 'clips' (the built-in motion at two starts) standing for two files; the regimes' sensor options are
    the sweep's own (tested there): here the study's machinery is under test. Returns the files' paths."""
    from artrack.core.humans import default_motion

    clips = {"arms": tiny, "walk": prepare_clip(default_motion(), 5, points=60, start=50)}
    monkeypatch.setattr(sw_execute, "_prepare",
                        lambda spec, path: dataclasses.replace(clips[clip_name(path)], name=clip_name(path)))
    files = []
    for n in clips:
        (tmp_path / f"{n}.bvh").write_text(n)
        files.append(str(tmp_path / f"{n}.bvh"))
    return files


def test_small_study_end_to_end_on_two_workers_and_resumes(tmp_path, monkeypatch, tiny):
    files = _two_clips(tmp_path, monkeypatch, tiny)
    base = sw.SweepSpec(clips=tuple(files), priors=("angular", "projected"), particles=(4,), trials=1,
                        frames=5, points=60, protocol="fair")
    out = tmp_path / "study"
    first = st.run_study(base, ("baseline", "15hz"), out, pipelines=("paper",), n_workers=2)
    assert all(o.complete and not o.failures for o in first.values())
    assert sum(o.ran for o in first.values()) == 2 * 2 * 2
    text = (out / "study.md").read_text()
    assert "## When do the spatial priors help?" in text and "## paper/baseline" in text and "## paper/15hz" in text
    assert "projected" in text and "lowest error at equal compute" in text
    specs = st.study_specs(base, ("baseline", "15hz"))
    assert list(specs) == ["paper/baseline", "paper/15hz"]
    rows = {r: sw.read_results(s, out / r) for r, s in specs.items()}
    # the regimes are separate sweeps with their own settings
    assert (out / "paper/15hz" / "sweep.json").is_file() and "frame_step" in (out / "paper/15hz" / "sweep.json").read_text()
    doc = json.loads((out / "verdicts.json").read_text())
    assert {r["regime"] for r in doc["verdicts"]} == {"baseline", "15hz"}
    assert {r["prior"] for r in doc["verdicts"]} == {"projected"} and doc["ablations"] == []
    # interrupted study: a run file lost; the rerun runs only that one and gives the same rows
    lost = sorted((out / "paper/baseline" / "runs").glob("*.json"))[0]
    lost.unlink()
    again = st.run_study(base, ("baseline", "15hz"), out, pipelines=("paper",), n_workers=2)
    assert again["paper/baseline"].ran == 1 and again["paper/15hz"].ran == 0
    for r, spec in specs.items():
        new = sw.read_results(spec, out / r)
        strip = [("seconds_per_frame", "fps", "stage_ms")]
        assert [{k: v for k, v in x.items() if k not in strip[0]} for x in new] == \
            [{k: v for k, v in x.items() if k not in strip[0]} for x in rows[r]]


def test_arms_with_the_same_training_train_their_libraries_once(tmp_path, monkeypatch, tiny):
    # baseline and points-100 change only the sensor: one training, used by both; 15hz trains its own
    files = _two_clips(tmp_path, monkeypatch, tiny)
    base = sw.SweepSpec(clips=tuple(files), priors=("angular",), particles=(4,), trials=1, frames=5, points=60,
                        protocol="fair")
    said = []
    out = tmp_path / "study"
    st.run_study(base, ("baseline", "points-100", "15hz"), out, pipelines=("paper",), n_workers=1,
                 on_status=said.append)
    trained = [m.split(":")[0] for m in said if "learning and calibrating" in m]
    assert sorted(trained) == ["arms", "arms", "walk", "walk"]   # baseline's two and 15hz's two
    specs = st.study_specs(base, ("baseline", "points-100", "15hz"))
    assert st.training_key(specs["paper/baseline"]) == st.training_key(specs["paper/points-100"])
    assert st.training_key(specs["paper/baseline"]) != st.training_key(specs["paper/15hz"])
    for n in ("arms", "walk"):
        a = (out / "paper/baseline" / n / "fair-library.json").read_text()
        assert (out / "paper/points-100" / n / "fair-library.json").read_text() == a
