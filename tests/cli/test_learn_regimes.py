"""``artrack learn --regimes`` and ``artrack track --start-velocity``: end to end on shared clips."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from artrack.cli import app
from artrack.priors.library.files import load_prior_library
from artrack.priors.library.regimes import RegimeLibrary

runner = CliRunner()


def _clips(data_dir):
    return [str(data_dir / "bandai" / f) for f in ("bye_normal_001.bvh", "walk_normal_001.bvh")]


def test_two_regimes_are_learned_into_one_file_and_tracked(data_dir, tmp_path):
    out = tmp_path / "regimes.json"
    r = runner.invoke(app, ["learn", *_clips(data_dir), "--out", str(out), "--no-calibrate", "--quiet",
                            "--regimes"])
    assert r.exit_code == 0, r.output
    lib = load_prior_library(out)
    assert isinstance(lib, RegimeLibrary)
    assert lib.moving.velocity_scope == "legs" and lib.standing.velocity_scope == "root"
    assert lib.n_clips == 2 and lib.source == f"regimes:{out} (moving and standing, 2 clips)"
    run = tmp_path / "run"
    r = runner.invoke(app, ["track", _clips(data_dir)[1], "-n", "8", "-t", "3", "--sim-points", "200", "-q",
                            "-o", str(run), "--library", str(out), "--no-start-velocity"])
    assert r.exit_code == 0, r.output
    m = json.loads((run / "metrics.json").read_text())
    assert m["prior_source"] == f"{lib.source}: moving" and m["dynamics"] == "constant-velocity"
    assert m["regime"]["regime"] == "moving" and m["regime"]["speed_m_s"] > 0.3  # the walk, walking
    assert m["config"]["start_velocity"] is False
    assert "start-velocity = false" in (run / "config.toml").read_text()


def test_a_regimes_file_with_a_broken_regime_names_the_file_and_the_regime(data_dir, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "artrack-prior-regimes", "format_version": 1, "moving": {}}))
    r = runner.invoke(app, ["track", _clips(data_dir)[0], "-n", "4", "-t", "3", "-q", "-o", str(tmp_path / "r"),
                            "--library", str(bad)])
    assert r.exit_code == 2 and str(bad) in r.output and "moving regime" in r.output
    assert "Traceback" not in r.output
