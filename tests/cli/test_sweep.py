"""``artrack sweep`` end to end, on a real clip, with the real tracker, on a LocalCluster.

The CI sweep: 2 particle counts × 3 priors × 2 trials × 20 frames of the
shortest shared clip, 300 points a frame.
"""

from __future__ import annotations

import csv
import re

import numpy as np
import pytest
from typer.testing import CliRunner

from artrack.experiments import sweep as sw
from artrack.cli import app

from ..conftest import needs_data

runner = CliRunner()
pytestmark = needs_data

SMALL = ["--particles", "10,20", "--trials", "2", "--frames", "20", "--sim-points", "300", "--quiet"]


@pytest.fixture(scope="module")
def clip_path(data_dir):
    return str(data_dir / "bandai" / "bye_normal_001.bvh")  # the shortest shared clip


def _sweep(clip_path, out, *extra):
    res = runner.invoke(app, ["sweep", clip_path, "--out", str(out), *SMALL, *extra])
    assert res.exit_code == 0, res.output
    return res


def _rows(out):
    with open(out / "results.csv") as fh:
        return list(csv.DictReader(fh))


def _no_timing(rows):
    return [{k: v for k, v in r.items() if k != "seconds_per_frame"} for r in rows]


@pytest.fixture(scope="module")
def small_sweep(clip_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "two_workers"
    _sweep(clip_path, out, "--workers", "2")
    return out


def test_small_sweep_writes_csv_figure_and_report(small_sweep, clip_path):
    out = small_sweep
    with open(out / "results.csv") as fh:
        header = fh.readline().strip()
    assert header == "clip,prior,particles,trial,seed,error_m,smoothness_m,seconds_per_frame,mean_ess"
    rows = _rows(out)
    assert [(r["clip"], r["prior"], r["particles"], r["trial"]) for r in rows] == [
        ("bye_normal_001", p, n, t) for p in ("angular", "projected", "tangent") for n in ("10", "20")
        for t in ("0", "1")]
    spec = sw.SweepSpec(clips=(clip_path,), particles=(10, 20), trials=2, frames=20, points=300)
    for r in rows:
        key = sw.RunKey(r["clip"], r["prior"], int(r["particles"]), int(r["trial"]))
        assert int(r["seed"]) == sw.run_seed(0, key)
        assert 0 < float(r["error_m"]) < 0.5           # metres: a tracker that follows the person
        assert 0 < float(r["smoothness_m"]) < 0.1
        assert 0 < float(r["seconds_per_frame"]) < 5
        assert 1 <= float(r["mean_ess"]) <= int(r["particles"])
    assert len(set(r["seed"] for r in rows)) == 12
    assert len(list((out / "runs").glob("*.json"))) == 12

    # the figure: a real PNG with three panels' worth of width
    from matplotlib.image import imread

    img = imread(out / "bye_normal_001" / "fig4.png")
    assert img.ndim == 3 and img.shape[1] > 2 * img.shape[0]
    assert img[..., :3].std() > 0.05                   # not a blank canvas

    # the report: ground truth, tables whose numbers are the CSV's, orderings and a verdict on each finding
    report = (out / "report.md").read_text()
    assert "**Ground truth: the recorded motion capture**" in report
    assert "Runs: 12 of 12 done." in report
    summary = sw.summarise(sw.read_results(spec, out))["bye_normal_001"]
    for prior in ("angular", "projected", "tangent"):
        mean, sd, _ = summary[prior][10]["error_m"]
        errs = [float(r["error_m"]) for r in rows if r["prior"] == prior and r["particles"] == "10"]
        assert mean == pytest.approx(np.mean(errs)) and sd == pytest.approx(np.std(errs, ddof=1))
        assert f"{mean:.4f} ± {sd:.4f}" in report
    order = sw.orderings(summary)
    assert f"| 10 | {order[10]} |" in report
    verdicts = re.findall(r"^- (.*?): \*\*(agrees|does not agree)\*\* — ", report, flags=re.M)
    assert len(verdicts) == 4
    assert verdicts[0][0].startswith("Error: projected < tangent < angular at every particle count")
    assert "### Error at equal compute" in report


def test_rerun_skips_everything_and_keeps_the_rows(small_sweep, clip_path):
    before = (small_sweep / "results.csv").read_text()
    res = runner.invoke(app, ["sweep", clip_path, "--out", str(small_sweep), *SMALL[:-1], "--workers", "1"])
    assert res.exit_code == 0, res.output
    assert "0 runs done now, 12 already done, 12 of 12 in all" in res.output
    assert (small_sweep / "results.csv").read_text() == before


def test_one_and_two_workers_give_identical_rows(small_sweep, clip_path, tmp_path):
    _sweep(clip_path, tmp_path / "one", "--workers", "1")
    assert _no_timing(_rows(tmp_path / "one")) == _no_timing(_rows(small_sweep))


def test_interrupted_then_resumed_sweep_equals_the_uninterrupted_one(small_sweep, clip_path, tmp_path):
    out = tmp_path / "cut"
    _sweep(clip_path, out, "--workers", "2", "--limit", "5")
    assert len(_rows(out)) == 5
    res = runner.invoke(app, ["sweep", clip_path, "--out", str(out), *SMALL, "--dry-run"])
    assert res.exit_code == 0
    status = [line.split("\t")[-1] for line in res.stdout.strip().splitlines()]
    assert status == ["done"] * 5 + ["pending"] * 7
    _sweep(clip_path, out, "--workers", "2")
    assert _no_timing(_rows(out)) == _no_timing(_rows(small_sweep))


def test_dry_run_lists_the_tasks_and_writes_nothing(clip_path, tmp_path):
    res = runner.invoke(app, ["sweep", clip_path, "--out", str(tmp_path / "d"), *SMALL, "--dry-run"])
    assert res.exit_code == 0, res.output
    lines = res.stdout.strip().splitlines()
    assert len(lines) == 12
    clip, prior, n, trial, seed, status = lines[0].split("\t")
    assert (clip, prior, n, trial, status) == ("bye_normal_001", "angular", "10", "0", "pending")
    assert int(seed) == sw.run_seed(0, sw.RunKey(clip, prior, 10, 0))
    assert not (tmp_path / "d").exists()


def test_other_settings_into_the_same_folder_are_refused(small_sweep, clip_path):
    res = runner.invoke(app, ["sweep", clip_path, "--out", str(small_sweep), "--particles", "10,20", "--trials",
                              "2", "--frames", "25", "--sim-points", "300", "--quiet"])
    assert res.exit_code == 2
    assert "holds a sweep made with other settings (frames: 20 there, 25 now)" in res.output


@pytest.mark.parametrize("args, message", [
    (["--prior", "angular,gaussian"], "got 'gaussian'"),
    (["--particles", "10,x"], "comma-separated integers"),
    (["--ground-truth", "truth"], "'truth'"),
])
def test_bad_arguments_are_clear_errors(clip_path, tmp_path, args, message):
    res = runner.invoke(app, ["sweep", clip_path, "--out", str(tmp_path / "x"), "--quiet", *args])
    assert res.exit_code == 2
    assert message in res.output


def test_missing_clip_is_a_clear_error(tmp_path):
    res = runner.invoke(app, ["sweep", str(tmp_path / "nope.bvh"), "--out", str(tmp_path / "x")])
    assert res.exit_code == 2 and "BVH file not found" in res.output


def test_pseudo_ground_truth_sweep(clip_path, tmp_path):
    """--ground-truth pf: a projected-prior filter's estimate is the truth; the report says so, with its error."""
    out = tmp_path / "pf"
    args = ["sweep", clip_path, "--out", str(out), "--prior", "angular,projected", "--particles", "10",
            "--trials", "1", "--frames", "10", "--sim-points", "200", "--ground-truth", "pf", "--gt-particles", "60",
            "--quiet", "--workers", "2"]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    truth = np.load(out / "bye_normal_001" / "pseudo_truth.npy")
    assert truth.shape[0] == 10 and truth.shape[2] == 3
    report = (out / "report.md").read_text()
    assert "**Ground truth: a 60-particle filter with the projected prior**" in report
    m = re.search(r"Pseudo-ground-truth \(60 particles, projected prior, seed \d+\): error against the "
                  r"recording E = (\d\.\d{4}) m", report)
    assert m and 0 < float(m.group(1)) < 0.5
    # resuming reuses the saved pseudo-ground-truth rather than running it again, and the
    # run measured against the copy read back from disk gives the same bits as before
    before = _no_timing(_rows(out))
    (out / "runs" / "bye_normal_001__angular__10__0.json").unlink()
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    np.testing.assert_array_equal(np.load(out / "bye_normal_001" / "pseudo_truth.npy"), truth)
    assert _no_timing(_rows(out)) == before


def test_existing_scheduler_gives_the_same_rows(small_sweep, clip_path, tmp_path):
    """--scheduler tcp://HOST:PORT: the same sweep on a cluster that was already running."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0",
                      env={"NUMBA_NUM_THREADS": "1"}) as cluster:
        assert cluster.scheduler_address.startswith("tcp://")
        out = tmp_path / "remote"
        _sweep(clip_path, out, "--scheduler", cluster.scheduler_address, "--prior", "angular")
    mine = [r for r in _no_timing(_rows(small_sweep)) if r["prior"] == "angular"]
    assert _no_timing(_rows(out)) == mine
