"""``artrack learn --velocity`` and ``--factor``: the every-DoF velocity and the factor's criterion."""

from __future__ import annotations

from typer.testing import CliRunner

from artrack.cli import app
from artrack.models.priors.library import load_library

runner = CliRunner()


def _clips(data_dir):
    return [str(data_dir / "bandai" / f) for f in ("bye_normal_001.bvh", "raise-up-both-hands_normal_001.bvh")]


def test_velocity_on_every_dof(data_dir, tmp_path):
    out = tmp_path / "all.json"
    r = runner.invoke(app, ["learn", *_clips(data_dir), "--out", str(out), "--no-calibrate", "--quiet",
                            "--velocity", "all"])
    assert r.exit_code == 0, r.output
    lib = load_library(out)
    assert lib.velocity_scope == "all" and set(lib.velocity) == set(lib.dof_names)
    r = runner.invoke(app, ["track", _clips(data_dir)[1], "-n", "8", "-t", "3", "--prior", "angular", "-q",
                            "-o", str(tmp_path / "run"), "--priors", str(out)])
    assert r.exit_code == 0, r.output


def test_bad_options_are_clean_errors(data_dir, tmp_path):
    r = runner.invoke(app, ["learn", *_clips(data_dir), "--out", str(tmp_path / "x.json"), "--factor", "best"])
    assert r.exit_code == 2 and "--factor must be one of energy, tracking" in r.output
    r = runner.invoke(app, ["learn", *_clips(data_dir), "--out", str(tmp_path / "x.json"), "--no-calibrate",
                            "-q", "--velocity", "arms"])
    assert r.exit_code == 2 and "velocity must be one of root, all, legs" in r.output
