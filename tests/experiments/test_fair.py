"""The fair protocol, the sensitivity runs and the paper protocol's rows.

* the paper protocol's rows equal those main's code computed (``paper_rows_main.json``, computed by
  the code of commit cdbe9ae with the same seeds) — adding priors, protocols and regimes changed none;
* ``--protocol fair`` never learns or calibrates on the scored clip: a scored clip whose own motion
  would give absurd variances is trained and tracked exactly as a normal one;
* sensitivity runs share the seed of the protocol's own run and have their own files.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from artrack.experiments import fair
from artrack.experiments import sweep as sw
from artrack.experiments.run import prepare_clip
from artrack.experiments.sweep import execute as sw_execute

HERE = Path(__file__).parent


@pytest.fixture(scope="module")
def tiny():
    return prepare_clip(None, 6, points=100)


def _named(clip, name, start=0):
    """A copy of ``clip`` under another name, its motion shifted by ``start`` frames (another 'motion')."""
    from artrack.core.humans import default_motion

    other = prepare_clip(default_motion(), 6, points=100, start=start) if start else clip
    return dataclasses.replace(other, name=name)


def _poisoned(clip):
    """The clip with the same name, first pose, points and score (truth), but a motion whose fitted angles
    and recording would give absurd variances (jumps of radians and metres every frame)."""
    rng = np.random.default_rng(0)
    theta = clip.theta.copy()
    theta[1:] += 3.0 * rng.standard_normal(theta[1:].shape)
    rec = dataclasses.replace(clip.recorded, theta=clip.recorded.theta + 5.0)
    return dataclasses.replace(clip, theta=theta, recorded=rec)


class _SyncClient:
    """The part of a Dask client :func:`_train_fair` uses, run in this process."""

    class _Done:
        def __init__(self, value):
            self.value = value

        def result(self):
            return self.value

    def submit(self, fn, *args, pure=True, priority=0, **kwargs):
        return self._Done(fn(*args, **kwargs))


def test_paper_protocol_rows_are_those_of_main(tiny):
    golden = json.loads((HERE / "paper_rows_main.json").read_text())
    spec = sw.SweepSpec(clips=(None,), particles=(10,), trials=2, frames=6, points=100)
    keys = sw.tasks(spec)
    assert [(k.prior, k.trial) for k in keys] == [(g["prior"], g["trial"]) for g in golden]
    for k, g in zip(keys, golden):
        row = sw_execute.run_one(tiny, k, spec)
        assert "protocol" not in row and "factor" not in row
        for c in ("seed", "error_m", "smoothness_m", "mean_ess"):
            assert row[c] == g[c], (k, c)


def test_paper_fingerprint_has_no_new_keys_and_new_settings_are_fingerprinted(tmp_path):
    a, b = tmp_path / "a.bvh", tmp_path / "b.bvh"
    a.write_text("A"), b.write_text("B")
    paper = sw.SweepSpec(clips=(str(a), str(b)), frames=6)
    for k in ("protocol", "train", "frame_step", "depth_noise", "occlusion"):
        assert k not in paper.fingerprint()
    fp = sw.SweepSpec(clips=(str(a), str(b)), frames=6, protocol="fair", train=(str(b),), frame_step=2,
                      depth_noise=3, occlusion="0.3:0.7").fingerprint()
    assert fp["protocol"] == "fair" and set(fp["train"]) == {"b"} and fp["frame_step"] == 2
    assert fp["depth_noise"] == 3.0 and fp["occlusion"] == [0.3, 0.7]
    with pytest.raises(ValueError, match="other clips"):
        sw.SweepSpec(clips=(str(a),), protocol="fair")
    with pytest.raises(ValueError, match="fair protocol"):
        sw.SweepSpec(clips=(str(a),), train=(str(b),))
    with pytest.raises(ValueError, match="protocol"):
        sw.SweepSpec(clips=(str(a),), protocol="lenient")
    with pytest.raises(ValueError, match="std factors"):
        sw.SweepSpec(clips=(str(a),), std_factors=(0.0,))


def test_sensitivity_runs_share_the_main_seed_and_have_their_own_files():
    spec = sw.SweepSpec(clips=(None,), particles=(10, 20, 40), trials=2, std_factors=(2, 0.5))
    assert spec.std_factors == (0.5, 2.0) and spec.sensitivity_particles == (10, 40)
    keys = sw.tasks(spec)
    sens = [k for k in keys if k.factor]
    assert len(sens) == 3 * 2 * 2 * 2 and len(keys) == 3 * 3 * 2 + len(sens)
    k = sens[0]
    main = sw.RunKey(k.clip, k.prior, k.particles, k.trial)
    assert sw.run_seed(0, k) == sw.run_seed(0, main)
    assert k.filename != main.filename and main.filename == f"default__{k.prior}__{k.particles}__{k.trial}.json"


def test_fair_training_never_uses_the_scored_clip(tiny):
    a, b, c = _named(tiny, "a"), _named(tiny, "b", start=40), _named(tiny, "c", start=80)
    spec = sw.SweepSpec(clips=(None,), priors=("angular", "projected"), particles=(4,), trials=1, frames=6,
                        points=100)
    spec = dataclasses.replace(spec, calib_particles=4)
    object.__setattr__(spec, "protocol", "fair")  # three in-memory clips stand for the sweep's files
    key = sw.RunKey("a", "angular", 4, 0)
    results = []
    for scored in (a, _poisoned(a)):
        pool = {"a": scored, "b": b, "c": c}
        store = _MemStore()
        training = sw_execute._train_fair(spec, store, _SyncClient(), dict(pool), {n: None for n in pool},
                                          {"a": [key]}, lambda m: None)
        results.append(training["a"])
        assert training["a"]["angular"].clips == ("b", "c")
    for p in ("angular", "projected"):
        np.testing.assert_array_equal(results[0][p].variances, results[1][p].variances)
        assert results[0][p].factor == results[1][p].factor
        assert results[0][p].calibration == results[1][p].calibration
    # ... whereas the poisoned motion, were it learned from, would give absurd variances
    absurd = fair.pooled_variances("angular", [_poisoned(a)])
    assert absurd.max() > 1e3 * results[0]["angular"].variances.max()
    # the runs themselves: the poisoned clip's row is the normal clip's
    rows = [sw_execute.run_one(clip, sw.RunKey("a", p, 4, 0), spec, training=results[0])
            for clip in (a, _poisoned(a)) for p in ("angular", "projected")]
    for r0, r1 in zip(rows[:2], rows[2:]):
        assert {k: v for k, v in r0.items() if k not in ("seconds_per_frame", "fps", "stage_ms")} == \
            {k: v for k, v in r1.items() if k not in ("seconds_per_frame", "fps", "stage_ms")}
        assert r0["protocol"] == "fair" and r0["std_factor"] in fair.CALIBRATION_FACTORS


class _MemStore:
    """The training part of the sweep's store, in memory."""

    def __init__(self):
        self.info = {}

    def load_training(self, clip):
        return self.info.get(clip)

    def save_training(self, clip, training):
        self.info[clip] = training


def test_training_set_and_pooled_variances(tiny):
    a, b = _named(tiny, "a"), _named(tiny, "b", start=40)
    assert [c.name for c in fair.training_set("a", [a, b])] == ["b"]
    v = fair.pooled_variances("projected", [a, b])
    d = np.concatenate([np.diff(c.truth.reshape(len(c.truth), -1), axis=0) for c in (a, b)])
    np.testing.assert_allclose(v, np.maximum(d.var(axis=0), 1e-8))
    p = fair.make_prior("projected", a.model, v, 2.0)
    np.testing.assert_allclose(p.std, 2.0 * np.sqrt(v))
    assert fair.scaled_prior(p, 0.5).std == pytest.approx(np.sqrt(v))
    t = fair.Training("projected", v, 1.5, ("b",), {1.0: 0.02, 1.5: 0.01})
    assert fair.Training.from_json(json.loads(json.dumps(t.to_json()))).calibration == t.calibration
    with pytest.raises(ValueError, match="training clip"):
        fair.pooled_variances("angular", [])
