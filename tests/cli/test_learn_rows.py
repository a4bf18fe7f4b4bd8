"""``artrack learn --rows FILE``: an earlier study's rows summarised, with the paired verdicts."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from artrack.cli import app

runner = CliRunner()


def _row(source, seed, e, clip="walk"):
    return {"clip": clip, "prior": "projected", "particles": 50, "seed": seed, "source": source,
            "dynamics": "constant-velocity", "error_m": e, "max_frame_error_m": 2 * e}


def _study(tmp_path, rows, study="calibration", name="rows.json"):
    f = tmp_path / name
    f.write_text(json.dumps({"study": study, "frames": 60, "settings": "user", "rows": rows}))
    return f


def test_rows_are_summarised_with_each_cells_verdict(tmp_path):
    rows = [_row("calibrated", s, e) for s, e in enumerate([0.06, 0.09, 0.09])]
    rows += [_row("uncalibrated", s, e) for s, e in enumerate([0.05, 0.07, 0.06])]
    rows += [_row("calibrated", s, e, "bow") for s, e in enumerate([0.03, 0.02])]
    rows += [_row("uncalibrated", s, e, "bow") for s, e in enumerate([0.02, 0.03])]
    r = runner.invoke(app, ["learn", "--rows", str(_study(tmp_path, rows))])
    assert r.exit_code == 0, r.output
    assert "walk projected 50 calibrated constant-velocity E=8.00cm max=18.0cm" in r.output
    assert ("walk projected N=50: calibrated - uncalibrated = +2.00 ± 0.58 cm over 3 seeds (calibrated better "
            "in 0): worse (p = 0.037)") in r.output
    assert "bow projected N=50: calibrated - uncalibrated = +0.00 ± 1.00 cm over 2 seeds" in r.output
    assert "within noise" in r.output
    assert "1 of 2 cells worse at the one-sided 5 % level" in r.output


def test_bad_rows_files_and_arguments_are_clean_errors(tmp_path):
    good = _study(tmp_path, [_row("calibrated", 0, 0.05), _row("uncalibrated", 0, 0.04)])
    cases = [
        (["learn", "--rows", str(tmp_path / "missing.json")], "missing.json"),
        (["learn", "--evaluate", "layers", "--rows", str(good)], "holds a 'calibration' study"),
        (["learn", "x.bvh", "--rows", str(good)], "no CLIPS"),
        (["learn"], "give the CLIPS"),
        (["learn", "--evaluate", "calibration"], "--evaluate needs the CLIPS"),
    ]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"study": "calibration", "rows": 3}))
    cases.append((["learn", "--rows", str(bad)], "not the rows of an artrack learn --evaluate study"))
    short = _study(tmp_path, [_row("calibrated", 0, 0.05), {"clip": "walk", "prior": "projected"}], name="short.json")
    cases.append((["learn", "--rows", str(short)], "row 1 has no particles, seed, source"))
    for args, words in cases:
        r = runner.invoke(app, args)
        assert r.exit_code == 2, (args, r.output)
        assert words in r.output, (args, r.output)
    r = runner.invoke(app, ["learn", "--rows", str(good)])
    assert r.exit_code == 0 and "over 1 seed (calibrated better in 0): one seed" in r.output, r.output
