"""The sweep's machinery: seeds, the grid, the resume store, the summary and findings, Dask execution.

The execution tests that check resuming after an interruption or a killed
worker inject a tiny deterministic tracking function (``fake_track``) so they
exercise only the machinery; the real tracker is tested end to end in
``test_cli_sweep.py`` and in ``test_real_sweep_in_process`` below.
"""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from artrack.experiments import sweep as sw
from artrack.experiments.sweep import execute as sw_execute
from artrack.experiments.sweep import spec as sw_spec
from artrack.tracking.config import PRIOR_NAMES


# ----------------------------------------------------------------------------- a deterministic stand-in
def fake_track(clip, config, seed, *, learn_from=None):
    """Metrics that are a fixed function of (prior, particles, seed): no tracking at all."""
    rng = np.random.default_rng(seed)
    base = {"angular": 0.10, "projected": 0.05, "tangent": 0.07}[config.prior]
    err = base / np.sqrt(config.particles) + 1e-3 * rng.random()
    metrics = {"error_m": float(err), "smoothness_m": float(base / 10 + 1e-4 * rng.random()),
               "seconds_per_frame": 1e-4 * config.particles, "mean_ess": config.particles / 2.0,
               "frames": clip.n_frames}
    # positions of every model point, for the pseudo-ground-truth (a fixed function of the seed too)
    positions = 0.01 * rng.random((clip.n_frames, clip.model.n_joints, 3))
    return SimpleNamespace(metrics=metrics, positions=positions)


def _die_the_first_time():
    """Kill this worker process unless the marker file $ARTRACK_TEST_KILL_MARKER exists (and create it)."""
    try:
        # O_EXCL: of two workers that reach this at once, only one dies
        os.close(os.open(os.environ["ARTRACK_TEST_KILL_MARKER"], os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return
    os._exit(1)


def killing_track(clip, config, seed, *, learn_from=None):
    """Like fake_track, but the first real run of prior 'tangent' kills its worker process."""
    if config.prior == "tangent" and config.particles == 20:
        _die_the_first_time()
    return fake_track(clip, config, seed, learn_from=learn_from)


@pytest.fixture(scope="module")
def tiny_clip():
    from artrack.tracking.clip import prepare_clip

    return prepare_clip(None, 6, points=100)


@pytest.fixture
def prepared(monkeypatch, tiny_clip):
    """The machinery tests' clip, prepared once (the client's preparation step is not under test here)."""
    monkeypatch.setattr(sw_execute, "_prepare", lambda spec, path: tiny_clip)


def _spec(**kw):
    base = dict(clips=(None,), particles=(10, 20), trials=2, frames=6, points=100)
    base.update(kw)
    return sw.SweepSpec(**base)


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def _no_timing(rows):
    return [{k: v for k, v in r.items() if k != "seconds_per_frame"} for r in rows]


# ----------------------------------------------------------------------------- spec and grid
def test_spec_canonicalises_and_validates(tmp_path):
    s = sw.SweepSpec(clips=(None,), priors=("tangent", "angular", "tangent"), particles=(50, 25, 50), trials=3)
    assert s.priors == ("angular", "tangent")
    assert s.particles == (25, 50)
    assert s.clip_names == ("default",)
    with pytest.raises(ValueError, match="priors must be among"):
        sw.SweepSpec(priors=("angular", "gaussian"))
    with pytest.raises(ValueError, match="particle counts"):
        sw.SweepSpec(particles=(0, 10))
    with pytest.raises(ValueError, match="particle counts"):
        sw.SweepSpec(particles=(2.5,))
    with pytest.raises(ValueError, match="trials"):
        sw.SweepSpec(trials=0)
    with pytest.raises(ValueError, match="frames"):
        sw.SweepSpec(frames=1)
    with pytest.raises(ValueError, match="ground truth"):
        sw.SweepSpec(ground_truth="mocap")
    with pytest.raises(ValueError, match="not found"):
        sw.SweepSpec(clips=(str(tmp_path / "missing.bvh"),))
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    (a / "x.bvh").write_text("HIERARCHY"), (b / "x.bvh").write_text("HIERARCHY")
    with pytest.raises(ValueError, match="unique"):
        sw.SweepSpec(clips=(str(a / "x.bvh"), str(b / "x.bvh")))
    with pytest.raises(ValueError, match="resampling|scheme"):
        sw.SweepSpec(resampling="bogus")


def test_tasks_canonical_order_and_count():
    s = _spec(particles=(20, 10), trials=3)
    keys = sw.tasks(s)
    assert len(keys) == 1 * 3 * 2 * 3
    assert keys[0] == sw.RunKey("default", "angular", 10, 0)
    assert keys[-1] == sw.RunKey("default", "tangent", 20, 2)
    assert keys == sorted(keys, key=lambda k: (PRIOR_NAMES.index(k.prior), k.particles, k.trial))
    assert keys[0].filename == "default__angular__10__0.json"


def test_seed_depends_on_the_key_alone():
    k = sw.RunKey("wave", "projected", 250, 3)
    s = sw.run_seed(0, k)
    assert isinstance(s, int) and 0 <= s < 2 ** 63
    # the definition: a spawn-tree child of the root, addressed by the key
    h = int.from_bytes(__import__("hashlib").sha256(b"wave").digest()[:4], "big")
    child = np.random.SeedSequence(0, spawn_key=(0, h, 1, 250, 3))
    hi, lo = child.generate_state(2, np.uint32)
    assert s == ((int(hi) << 32) | int(lo)) & (2 ** 63 - 1)
    # the same in a bigger grid or another order; different for every other key
    small = {k: sw.run_seed(0, k) for k in sw.tasks(_spec(particles=(10,), trials=1))}
    big = {k: sw.run_seed(0, k) for k in reversed(sw.tasks(_spec(particles=(10, 20, 30), trials=4)))}
    assert all(big[k] == v for k, v in small.items())
    assert len(set(big.values())) == len(big)
    assert sw.run_seed(1, k) != s
    assert sw.gt_seed(0, "wave", 10000) not in big.values()


# ----------------------------------------------------------------------------- the store
def test_store_fingerprint_check_and_atomic_files(tmp_path):
    s = _spec()
    store = sw.RunStore(tmp_path / "out")
    store.init(s)
    fp = json.loads(store.settings_path.read_text())["fingerprint"]
    assert fp["frames"] == 6 and fp["clips"] == {"default": "builtin"}
    # a bigger grid with the same settings is fine; other settings are not
    store.init(_spec(particles=(10, 20, 40), trials=5))
    with pytest.raises(sw.SweepSettingsError, match=r"frames: 6 there, 7 now"):
        store.init(_spec(frames=7))
    with pytest.raises(sw.SweepSettingsError, match="points"):
        sw.plan(_spec(points=101), tmp_path / "out")
    # a run file is trusted only with the seed its key gives (issue 15: edited seeds are recomputed)
    seed = sw.run_seed(0, sw.RunKey("default", "angular", 10, 0))
    row = {"clip": "default", "prior": "angular", "particles": 10, "trial": 0, "seed": seed, "error_m": 0.1,
           "smoothness_m": 0.01, "seconds_per_frame": 0.001, "mean_ess": 3.0}
    store.save(row)
    assert store.load(sw.RunKey("default", "angular", 10, 0)) == row
    assert [p.name for p in store.runs.iterdir()] == ["default__angular__10__0.json"]  # no temp files left
    # a truncated or foreign file counts as not done
    store.path(sw.RunKey("default", "angular", 10, 1)).write_text('{"clip": "default"')
    assert not store.done(sw.RunKey("default", "angular", 10, 1))
    done = [d for _, _, d in sw.plan(s, tmp_path / "out")]
    assert done == [True] + [False] * 11


def test_code_fingerprint_follows_result_code_not_presentation(tmp_path, monkeypatch):
    """A copy of the package: editing the tracker changes the hash, editing a figure does not."""
    import shutil

    pkg = tmp_path / "artrack"
    shutil.copytree(sw.package_root(), pkg, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(sw_spec, "package_root", lambda: pkg)

    real = sw_spec.code_fingerprint

    def fresh():
        real.cache_clear()
        return real()

    try:
        base = fresh()
        assert len(base) == 16 and fresh() == base
        with open(pkg / "viz" / "track.py", "a") as f:
            f.write("\n# a figure's comment\n")
        with open(pkg / "cli" / "track.py", "a") as f:
            f.write("\n# a command's comment\n")
        assert fresh() == base
        with open(pkg / "filter" / "tracker.py", "a") as f:
            f.write("\n# the tracker changed\n")
        changed = fresh()
        assert changed != base
        store = sw.RunStore(tmp_path / "out")
        monkeypatch.setattr(sw_spec, "code_fingerprint", lambda: base)
        store.init(_spec())
        monkeypatch.setattr(sw_spec, "code_fingerprint", lambda: changed)
        with pytest.raises(sw.SweepSettingsError, match=f"code: '{base}' there, '{changed}' now"):
            store.init(_spec())
    finally:
        real.cache_clear()  # the next caller hashes the real package again


def test_changed_clip_file_is_refused(tmp_path, wave_path):
    clip = tmp_path / "clip.bvh"
    clip.write_bytes(Path(wave_path).read_bytes())
    s = sw.SweepSpec(clips=(str(clip),), particles=(10,), trials=1, frames=5)
    sw.RunStore(tmp_path / "out").init(s)
    clip.write_bytes(Path(wave_path).read_bytes() + b"\n")
    with pytest.raises(sw.SweepSettingsError, match="clip clip: file changed"):
        sw.RunStore(tmp_path / "out").init(s)


# ----------------------------------------------------------------------------- summary and findings
def _synthetic_rows(errors, smooth, times, trials=2):
    rows = []
    for prior in errors:
        for n in errors[prior]:
            for t in range(trials):
                d = (t - 0.5) * 2e-3
                rows.append({"clip": "c", "prior": prior, "particles": n, "trial": t, "seed": 0,
                             "error_m": errors[prior][n] + d, "smoothness_m": smooth[prior][n] + d / 10,
                             "seconds_per_frame": times[prior][n], "mean_ess": n / 3})
    return rows


PAPER_LIKE = dict(
    errors={"angular": {25: 0.30, 250: 0.22, 1500: 0.15}, "projected": {25: 0.20, 250: 0.14, 1500: 0.10},
            "tangent": {25: 0.25, 250: 0.18, 1500: 0.12}},
    smooth={"angular": {25: 0.20, 250: 0.15, 1500: 0.10}, "projected": {25: 0.05, 250: 0.04, 1500: 0.03},
            "tangent": {25: 0.06, 250: 0.05, 1500: 0.04}},
    times={"angular": {25: 0.10, 250: 1.0, 1500: 6.0}, "projected": {25: 0.12, 250: 1.1, 1500: 7.0},
           "tangent": {25: 0.2, 250: 2.0, 1500: 12.0}},
)


def test_summary_orderings_and_findings_agree_with_a_paper_like_sweep():
    summary = sw.summarise(_synthetic_rows(**PAPER_LIKE))["c"]
    mean, sd, n = summary["projected"][25]["error_m"]
    assert (mean, n) == (pytest.approx(0.20), 2)
    assert sd == pytest.approx(np.std([0.199, 0.201], ddof=1))
    assert sw.orderings(summary) == {25: "projected < tangent < angular", 250: "projected < tangent < angular",
                                     1500: "projected < tangent < angular"}
    assert sw.orderings(summary, "seconds_per_frame")[25] == "angular < projected < tangent"
    eq = sw.equal_compute(summary)
    assert eq["overlap"] and eq["budgets"][0] == pytest.approx(0.2) and eq["budgets"][-1] == pytest.approx(6.0)
    # at 6 s/frame: angular 0.15 (its 1500), projected between 250 and 1500 in log time
    assert eq["error"]["angular"][-1] == pytest.approx(0.15)
    f = sw.findings(summary)
    assert [a for _, a, _ in f] == [True, True, True, True]
    assert "holds at 3 of 3 particle counts" in f[0][2]


def test_findings_say_plainly_when_they_do_not_agree():
    errors = {k: dict(v) for k, v in PAPER_LIKE["errors"].items()}
    errors["tangent"][250] = 0.10          # tangent beats projected at 250
    smooth = {k: dict(v) for k, v in PAPER_LIKE["smooth"].items()}
    smooth["tangent"][1500] = 0.09         # smoother than angular (0.10), but not by 20 %
    times = {k: dict(v) for k, v in PAPER_LIKE["times"].items()}
    times["projected"] = {25: 0.5, 250: 5.0, 1500: 30.0}   # projected much slower: loses at equal compute
    f = sw.findings(sw.summarise(_synthetic_rows(errors, smooth, times))["c"])
    assert [a for _, a, _ in f] == [False, False, False, False]
    assert "holds at 2 of 3 particle counts; not at N=250" in f[0][2]
    assert "tangent < projected < angular" in f[0][2]
    assert "smoother at every count, but not by 20% everywhere" in f[1][2]
    # one prior only: nothing to compare
    one = sw.summarise([r for r in _synthetic_rows(**PAPER_LIKE) if r["prior"] == "angular"])["c"]
    assert [a for _, a, _ in sw.findings(one)] == [None] * 4


# ----------------------------------------------------------------------------- execution (machinery)
def test_interrupt_then_resume_gives_the_uninterrupted_rows(tmp_path, prepared):
    s = _spec()
    full = sw.run_sweep(s, tmp_path / "full", n_workers=2, track_fn=fake_track)
    assert full.complete and full.ran == 12

    calls = []

    def stop_after_five(done, total, row):
        calls.append(done)
        if done == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sw.run_sweep(s, tmp_path / "cut", n_workers=2, track_fn=fake_track, progress=stop_after_five)
    saved = sorted(p.name for p in (tmp_path / "cut" / "runs").glob("*.json"))
    assert 5 <= len(saved) < 12
    # the CSV and report written at the interruption hold exactly the saved runs
    assert len(_rows(tmp_path / "cut" / "results.csv")) == len(saved)
    assert "The sweep is incomplete" in (tmp_path / "cut" / "report.md").read_text()
    again = sw.run_sweep(s, tmp_path / "cut", n_workers=1, track_fn=fake_track)
    assert again.skipped == len(saved) and again.ran == 12 - len(saved) and again.complete
    assert _rows(tmp_path / "cut" / "results.csv") == _rows(tmp_path / "full" / "results.csv")


def test_a_killed_worker_loses_only_its_run(tmp_path, monkeypatch, prepared):
    monkeypatch.setenv("ARTRACK_TEST_KILL_MARKER", str(tmp_path / "killed"))
    s = _spec()
    out = sw.run_sweep(s, tmp_path / "out", n_workers=2, track_fn=killing_track)
    assert (tmp_path / "killed").exists()       # a worker did die
    assert out.complete and not out.failures
    ref = sw.run_sweep(s, tmp_path / "ref", n_workers=1, track_fn=fake_track)
    assert ref.complete
    assert _rows(tmp_path / "out" / "results.csv") == _rows(tmp_path / "ref" / "results.csv")


def test_the_only_worker_dying_loses_the_scattered_clip_which_is_sent_again(tmp_path, monkeypatch, prepared):
    """With one worker, its death takes the only copy of the clip: the sweep must scatter it again."""
    monkeypatch.setenv("ARTRACK_TEST_KILL_MARKER", str(tmp_path / "killed"))
    s = _spec()
    lines = []
    out = sw.run_sweep(s, tmp_path / "out", n_workers=1, track_fn=killing_track, on_status=lines.append)
    assert (tmp_path / "killed").exists()
    assert out.complete and not out.failures, out.failures
    assert any("sending it again" in line for line in lines)
    sw.run_sweep(s, tmp_path / "ref", n_workers=1, track_fn=fake_track)
    assert _rows(tmp_path / "out" / "results.csv") == _rows(tmp_path / "ref" / "results.csv")


def killing_gt_track(clip, config, seed, *, learn_from=None):
    """Like fake_track, but the first pseudo-ground-truth filter (30 particles) kills its worker."""
    if config.particles == 30:
        with open(os.environ["ARTRACK_TEST_KILL_MARKER"] + ".starts", "a") as f:
            f.write("gt\n")  # one line each time the filter starts
        _die_the_first_time()
    return fake_track(clip, config, seed, learn_from=learn_from)


def test_the_only_worker_dying_in_the_pseudo_ground_truth_filter(tmp_path, monkeypatch, prepared):
    """--ground-truth pf: the filter every run waits for dies with the clip; both are sent again."""
    monkeypatch.setenv("ARTRACK_TEST_KILL_MARKER", str(tmp_path / "killed"))
    s = _spec(ground_truth="pf", gt_particles=30)
    lines = []
    out = sw.run_sweep(s, tmp_path / "out", n_workers=1, track_fn=killing_gt_track, on_status=lines.append)
    assert (tmp_path / "killed").exists()
    assert out.complete and not out.failures, out.failures
    assert any("sending it again" in line for line in lines), lines
    # started twice: the killed filter and one redo (not one a resubmitted run as well)
    assert (tmp_path / "killed.starts").read_text() == "gt\ngt\n"
    sw.run_sweep(s, tmp_path / "ref", n_workers=1, track_fn=fake_track)
    assert _rows(tmp_path / "out" / "results.csv") == _rows(tmp_path / "ref" / "results.csv")
    np.testing.assert_array_equal(np.load(tmp_path / "out" / "default" / "pseudo_truth.npy"),
                                  np.load(tmp_path / "ref" / "default" / "pseudo_truth.npy"))


def test_limit_runs_only_part_of_the_grid(tmp_path, prepared):
    s = _spec()
    part = sw.run_sweep(s, tmp_path, n_workers=1, track_fn=fake_track, limit=4)
    assert (part.ran, part.done, part.complete) == (4, 4, False)
    rows = _rows(tmp_path / "results.csv")
    assert [(r["prior"], r["particles"], r["trial"]) for r in rows] == [
        ("angular", "10", "0"), ("angular", "10", "1"), ("angular", "20", "0"), ("angular", "20", "1")]
    assert "Runs: 4 of 12 done" in (tmp_path / "report.md").read_text()


# ----------------------------------------------------------------------------- the real tracker
def test_real_sweep_in_process_reproduces_single_runs(tmp_path):
    """A real sweep (built-in motion): each row is what run_tracking gives with the recorded seed."""
    from artrack.tracking.clip import prepare_clip
    from artrack.tracking.run import run_tracking

    s = _spec(particles=(8,), trials=2, frames=8, priors=("angular", "projected", "tangent"))
    out = sw.run_sweep(s, tmp_path, n_workers=2)
    assert out.complete and not out.failures
    rows = _rows(tmp_path / "results.csv")
    assert len(rows) == 6
    clip = prepare_clip(None, 8, points=100)
    for r in rows:
        res = run_tracking(clip, s.track_config(r["prior"], int(r["particles"])), int(r["seed"]))
        assert float(r["error_m"]) == pytest.approx(res.metrics["error_m"], rel=1e-9, abs=1e-12)
        assert float(r["smoothness_m"]) == pytest.approx(res.metrics["smoothness_m"], rel=1e-9, abs=1e-12)
        assert float(r["mean_ess"]) == pytest.approx(res.metrics["mean_ess"], rel=1e-9)
    report = (tmp_path / "report.md").read_text()
    assert "Ground truth: the recorded motion capture" in report
