"""``artrack learn --velocity`` and ``--factor``: the every-DoF velocity and the factor's criterion."""

from __future__ import annotations

from typer.testing import CliRunner

from artrack.cli import app
from artrack.priors.library.pooled import load_library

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
                            "-o", str(tmp_path / "run"), "--library", str(out)])
    assert r.exit_code == 0, r.output


def test_bad_options_are_clean_errors(data_dir, tmp_path):
    r = runner.invoke(app, ["learn", *_clips(data_dir), "--out", str(tmp_path / "x.json"), "--factor", "best"])
    assert r.exit_code == 2 and all(w in r.output for w in ("--factor", "'best'", "'energy'", "'tracking'"))
    r = runner.invoke(app, ["learn", *_clips(data_dir), "--out", str(tmp_path / "x.json"), "--no-calibrate",
                            "-q", "--velocity", "arms"])
    assert r.exit_code == 2 and all(w in r.output for w in ("--velocity", "'arms'", "'root'", "'legs'"))
    r = runner.invoke(app, ["learn", *_clips(data_dir), "--out", str(tmp_path / "x.json"), "-q", "--regimes",
                            "--velocity", "all"])
    assert r.exit_code == 2 and r.output.startswith("error: --velocity is for a pooled library"), r.output
    r = runner.invoke(app, ["learn", *_clips(data_dir), "--out", str(tmp_path / "x.json"), "-q", "--mixture",
                            "--factor", "tracking"])
    assert r.exit_code == 2 and r.output.startswith("error: --factor tracking is for a pooled library"), r.output
    # an option of the other way of running learn is refused, not ignored
    r = runner.invoke(app, ["learn", *_clips(data_dir), "--out", str(tmp_path / "x.json"), "--seeds", "0,1"])
    assert r.exit_code == 2 and "--seeds is for --evaluate STUDY" in r.output
    r = runner.invoke(app, ["learn", *_clips(data_dir), "--evaluate", "loo", "--out", str(tmp_path / "x.json"),
                            "--no-calibrate"])
    assert r.exit_code == 2 and "--calibrate/--no-calibrate is for writing a library" in r.output
    assert not (tmp_path / "x.json").exists()


def test_regimes_learned_then_chosen_from_the_clouds(data_dir, tmp_path):
    """``learn --regimes`` writes a moving and a standing library; ``track --library`` picks one by the clouds."""
    import json

    from artrack.priors.library.files import load_prior_library
    from artrack.priors.library.regimes import RegimeLibrary

    out = tmp_path / "regimes.json"
    walk = str(data_dir / "bandai" / "walk_normal_001.bvh")
    r = runner.invoke(app, ["learn", *_clips(data_dir), walk, "--out", str(out), "--no-calibrate", "--regimes"])
    assert r.exit_code == 0, r.output
    assert "standing: 2 stretches" in r.output
    lib = load_prior_library(out)
    assert isinstance(lib, RegimeLibrary) and lib.moving.n_clips == 3 and lib.choice == "clouds"
    assert [s.split("[")[0] for s in lib.standing.provenance["stretches"]] == ["bye_normal_001",
                                                                                "raise-up-both-hands_normal_001"]
    for clip, regime, dynamics in ((_clips(data_dir)[0], "standing", "random-walk"),
                                   (walk, "moving", "constant-velocity")):
        run = tmp_path / regime
        r = runner.invoke(app, ["track", clip, "-n", "8", "-t", "12", "--prior", "angular", "-q", "-o", str(run),
                                "--library", str(out), "--layers", "1"])
        assert r.exit_code == 0, r.output
        m = json.loads((run / "metrics.json").read_text())
        assert m["regime"]["regime"] == regime and m["regime"]["choice"] == "clouds"
        assert m["dynamics"] == dynamics and m["prior_source"] == f"{lib.source}: {regime}"
    r = runner.invoke(app, ["learn", *_clips(data_dir), "--out", str(out), "--regimes", "--mixture", "-q"])
    assert r.exit_code == 2 and "--mixture and --regimes are two kinds of library: give at most one" in r.output
