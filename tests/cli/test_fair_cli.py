"""The command line of issue 12: ``track --prior brownian``, ``sweep --protocol fair`` with sensitivity, errors."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from artrack.cli import app

runner = CliRunner()


def test_track_with_the_brownian_prior(tmp_path, wave_path):
    r = runner.invoke(app, ["track", str(wave_path), "--prior", "brownian", "--frames", "3", "--particles", "6",
                            "--sim-points", "100", "--out", str(tmp_path / "run"), "-q"])
    assert r.exit_code == 0, r.output
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["prior"] == "brownian" and m["error_m"] > 0


def test_fair_sweep_with_sensitivity_and_a_bad_protocol(tmp_path, data_dir):
    clips = [str(data_dir / "bandai" / f) for f in ("wave-both-hands_normal_001.bvh", "punch_normal_001.bvh")]
    out = tmp_path / "sweep"
    args = ["sweep", *clips, "--out", str(out), "--protocol", "fair", "--prior", "angular,brownian",
            "--particles", "4", "--trials", "1", "--frames", "5", "--sim-points", "60", "--std-factors", "0.5,2",
            "--workers", "1", "-q"]
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    report = (out / "report.md").read_text()
    assert "**Protocol: fair**" in report and "### Sensitivity to the std factor" in report
    assert "### Fair training" in report and "punch_normal_001" in report
    for c in ("wave-both-hands_normal_001", "punch_normal_001"):
        assert (out / c / "sensitivity.png").is_file() and (out / c / "fair-library.json").is_file()
    assert len(list((out / "runs").glob("*__x*.json"))) == 2 * 2 * 2
    r = runner.invoke(app, ["sweep", *clips, "--out", str(tmp_path / "x"), "--protocol", "lenient"])
    assert r.exit_code == 2 and "--protocol" in r.output and "'lenient'" in r.output


def test_bench_priors_section_reports_every_prior_and_the_ratios(monkeypatch, data_dir):
    from artrack import bench
    from artrack.bench import priors as section

    # the section's shape, not the machine's speed: a tiny filter
    monkeypatch.setattr(section, "N_PARTICLES", 12)
    monkeypatch.setattr(section, "N_POINTS", 80)
    monkeypatch.setattr(section, "N_STEPS", 2)
    monkeypatch.setattr(section, "ROUNDS", 1)
    assert "priors" in bench.SECTIONS
    res = bench.run_section("priors")
    for p in ("angular", "projected", "tangent", "brownian", "projected_exact"):
        assert res[f"{p}_ms"] > 0 and res[f"{p}_predict_ms"] >= 0 and res[f"{p}_weigh_ms"] >= 0
    assert res["projected_exact_over_angular"] > 0 and res["projected_exact_iterations"] > 0
    # the ratio is of the unrounded times; the reported times are rounded to 1 µs (0.0005 ms each way)
    a, p = res["angular_ms"], res["projected_ms"]
    assert abs(res["projected_over_angular"] - p / a) <= 5e-4 + 5e-4 * (1 + p / a) / a
    assert res["particles"] == 12 and res["brownian_steps"] >= 1
