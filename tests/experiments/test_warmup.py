"""The kernels' warm-up before timing: it changes no result, runs once a setting, and speaks when slow."""

from __future__ import annotations

import time

import numpy as np

from artrack.tracking import warmup
from artrack.tracking.config import TrackConfig
from artrack.tracking.clip import prepare_clip
from artrack.tracking.run import run_tracking


def test_warm_up_changes_no_result_and_runs_once(monkeypatch):
    clip = prepare_clip(None, 5, points=120, sensor_seed=2)
    cfg = TrackConfig.paper(prior="angular", particles=12)
    cold = run_tracking(clip, cfg, 4, warm_up=False)
    monkeypatch.setattr(warmup, "_WARM", set())
    warm = run_tracking(clip, cfg, 4)
    assert np.array_equal(cold.theta, warm.theta) and cold.metrics["error_m"] == warm.metrics["error_m"]
    assert warmup.warm_up(clip, cfg, track=run_tracking) == 0.0  # already warm in this process


def test_a_slow_warm_up_says_so_on_stderr(monkeypatch, capsys):
    clip = prepare_clip(None, 4, points=60)
    calls = []

    def slow_track(short, config, seed, learn_from=None, warm_up=True):
        calls.append((short.n_frames, config.particles, warm_up))
        time.sleep(0.3)

    monkeypatch.setattr(warmup, "_WARM", set())
    monkeypatch.setattr(warmup, "NOTICE_AFTER_S", 0.05)
    seconds = warmup.warm_up(clip, TrackConfig.paper(prior="tangent", particles=200), track=slow_track)
    assert calls == [(3, 4, False)] and seconds >= 0.3
    err = capsys.readouterr().err
    assert "compiling the Numba kernels for the tangent prior" in err and "first run" in err
    assert "the speeds reported exclude it" in err
