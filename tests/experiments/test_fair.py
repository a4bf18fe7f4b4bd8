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
from artrack.tracking.clip import prepare_clip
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
    theta[1:] = clip.model.clip(theta[1:] + 3.0 * rng.standard_normal(theta[1:].shape))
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
        assert row["seed"] == g["seed"], k
        # bit for bit on the CPU that recorded them; Numba compiles for the host CPU, whose FMA and vector
        # width may change the last bits elsewhere (an AMD EPYC: 5e-16 relative in error_m)
        for c in ("error_m", "smoothness_m", "mean_ess"):
            assert row[c] == pytest.approx(g[c], rel=1e-12, abs=1e-15), (k, c)


def test_paper_fingerprint_has_no_new_keys_and_new_settings_are_fingerprinted(tmp_path):
    a, b = tmp_path / "a.bvh", tmp_path / "b.bvh"
    a.write_text("A"), b.write_text("B")
    paper = sw.SweepSpec(clips=(str(a), str(b)), frames=6)
    for k in ("protocol", "train", "frame_step", "depth_noise", "occlusion", "library"):
        assert k not in paper.fingerprint()
    fp = sw.SweepSpec(clips=(str(a), str(b)), frames=6, protocol="fair", train=(str(b),), frame_step=2,
                      depth_noise=3, occlusion="0.3:0.7").fingerprint()
    assert fp["protocol"] == "fair" and set(fp["train"]) == {"b"} and fp["frame_step"] == 2
    assert fp["depth_noise"] == 3.0 and fp["occlusion"] == [0.3, 0.7] and "library" not in fp
    # one clip, no --train: the bundled library, whose file is part of the settings
    assert "library" in sw.SweepSpec(clips=(str(a),), protocol="fair").fingerprint()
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


def _fair_spec():
    spec = sw.SweepSpec(clips=(None,), priors=("angular", "projected", "brownian"), particles=(4,), trials=1,
                        frames=6, points=100)
    object.__setattr__(spec, "protocol", "fair")  # in-memory clips stand for the sweep's files
    return spec


def test_fair_training_never_uses_the_scored_clip(tiny):
    a, b, c = _named(tiny, "a"), _named(tiny, "b", start=40), _named(tiny, "c", start=80)
    spec = _fair_spec()
    libs = []
    for scored in (a, _poisoned(a)):
        pool = {"a": scored, "b": b, "c": c}
        training = sw_execute._train_fair(spec, _MemStore(), _SyncClient(), dict(pool), {n: None for n in pool},
                                          {"a": [sw.RunKey("a", "angular", 4, 0)]}, lambda m: None)
        libs.append(training["a"])
        assert [x["name"] for x in training["a"].provenance["clips"]] == ["b", "c"]
    assert libs[0].variances == libs[1].variances and libs[0].calibration == libs[1].calibration
    # ... whereas a library that did learn from the poisoned motion is absurd
    absurd = fair.train([_poisoned(a), b])
    assert max(absurd.variances["random-walk"]["dofs"].values()) > \
        100 * max(libs[0].variances["random-walk"]["dofs"].values())
    # the runs themselves: the poisoned clip's rows are the normal clip's
    for p in spec.priors:
        rows = [sw_execute.run_one(clip, sw.RunKey("a", p, 4, 0), spec, training=libs[0]) for clip in (a, _poisoned(a))]
        r0, r1 = ({k: v for k, v in r.items() if k not in ("seconds_per_frame", "fps", "stage_ms")} for r in rows)
        assert r0 == r1
        assert r0["protocol"] == "fair" and r0["std_factor"] == fair.calibrated_factor(libs[0], p)
    # a sensitivity run: every std × factor / c*
    prior = sw_execute._prior_for(a, sw.RunKey("a", "tangent", 4, 0, 2.0), spec, libs[0])
    ref = fair.make_prior(libs[0], "tangent", a.model, a.frame_time)
    np.testing.assert_allclose(prior.std, ref.std * 2.0 / fair.calibrated_factor(libs[0], "tangent"))


class _MemStore:
    """The training part of the sweep's store, in memory."""

    def __init__(self):
        self.libs = {}

    def load_training(self, clip):
        return self.libs.get(clip)

    def save_training(self, clip, library):
        self.libs[clip] = library


def test_brownian_from_a_library_walks_with_the_projected_variances(tiny):
    lib = fair.train([_named(tiny, "b", start=40)])
    b = fair.make_prior(lib, "brownian", tiny.model, tiny.frame_time)
    p = fair.make_prior(lib, "projected", tiny.model, tiny.frame_time)
    assert b.name == "brownian"
    np.testing.assert_array_equal(b.variances, p.variances)
    assert fair.calibrated_factor(lib, "brownian") == fair.calibrated_factor(lib, "projected")
    assert [c.name for c in fair.training_set("a", [_named(tiny, "a"), _named(tiny, "b")])] == ["b"]
    with pytest.raises(ValueError, match="training clip"):
        fair.train([])


def test_paper_protocol_pins_the_exact_solver_and_the_fair_one_uses_the_default():
    # the paper protocol's reproducibility guarantee: its runs use the exact "lm" projection, whose
    # iterates its recorded rows were computed with; the fair protocol and explicit choices are free
    paper = sw.SweepSpec(clips=(None,), frames=6)
    assert paper.run_solver == "lm" and paper.track_config("projected", 10).solver == "lm"
    assert paper.gt_config().solver == "lm" and paper.fingerprint()["solver"] is None
    fair_spec = sw.SweepSpec(clips=(None,), frames=6, protocol="fair")
    assert fair_spec.run_solver is None and fair_spec.track_config("projected", 10).solver is None
    assert sw.SweepSpec(clips=(None,), frames=6, solver="lm-fast").run_solver == "lm-fast"
