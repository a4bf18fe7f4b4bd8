"""Config files: ``--config FILE.toml`` for ``track`` and ``sweep``, and the ``config.toml`` each run writes.

The round trip is the point: flags -> the run's config.toml -> ``--config`` ->
the same metrics, bit for bit (the speeds aside), on the built-in motion.
"""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest
from typer.testing import CliRunner

from artrack.cli import app
from artrack.cli._config import dumps_toml, load_config
from artrack.errors import ConfigError

runner = CliRunner()
TIMING = {"seconds_per_frame", "fps", "stage_ms"}
SMALL = ["--frames", "6", "--sim-points", "200", "-n", "20", "--quiet"]


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    """The built-in motion as a BVH file (``artrack track`` takes a clip)."""
    from artrack import default_motion, write_bvh

    path = tmp_path_factory.mktemp("clip") / "builtin.bvh"
    write_bvh(path, default_motion())
    return str(path)


def _track(*args):
    res = runner.invoke(app, ["track", *args])
    assert res.exit_code == 0, res.output
    return res


def _metrics(folder):
    return json.loads((folder / "metrics.json").read_text())


def test_flags_to_config_toml_to_the_same_run_bit_for_bit(tmp_path, clip):
    first = tmp_path / "first"
    _track(clip, *SMALL, "--prior", "angular", "--seed", "7", "--sensor-seed", "3", "--sigma", "0.12",
           "--scale", "neck.Rx=0.5", "--out", str(first))
    cfg = tomllib.loads((first / "config.toml").read_text())
    assert cfg["prior"] == "angular" and cfg["seed"] == 7 and cfg["sensor-seed"] == 3
    assert cfg["sigma"] == 0.12 and cfg["scale"] == ["neck.Rx=0.5"] and cfg["particles"] == 20
    assert cfg["out"] == str(first.resolve()) and cfg["bvh"] == clip  # paths absolute
    assert {"tau", "resampling", "estimator", "start", "ess-threshold"} <= set(cfg)  # the defaults too
    # every option that shapes a run, the filter's and the prior source's included
    assert {"layers", "solver", "dynamics", "limb-spread", "recovery", "trunk", "rays", "head", "sim-points",
            "partitioned"} <= set(cfg), sorted(cfg)
    again = tmp_path / "again"
    _track("--config", str(first / "config.toml"), "--out", str(again))
    a, b = _metrics(first), _metrics(again)
    assert a.keys() == b.keys()
    assert {k: v for k, v in a.items() if k not in TIMING} == {k: v for k, v in b.items() if k not in TIMING}
    with np.load(first / "estimate.npz") as za, np.load(again / "estimate.npz") as zb:
        assert np.array_equal(za["theta"], zb["theta"]) and np.array_equal(za["points"], zb["points"])
    # the repeat's own config differs only in its output folder
    cfg2 = tomllib.loads((again / "config.toml").read_text())
    assert {k: v for k, v in cfg2.items() if k != "out"} == {k: v for k, v in cfg.items() if k != "out"}


def test_flags_override_the_file_and_underscore_keys_work(tmp_path, clip):
    conf = tmp_path / "run.toml"
    conf.write_text(f'bvh = "{clip}"\nprior = "angular"\nparticles = 30\nsensor_seed = 2\nframes = 5\nsim-points = 200\n'
                    f'out = "{tmp_path / "from-file"}"\nquiet = true\n')
    _track("--config", str(conf), "-n", "12", "--out", str(tmp_path / "flag"))
    m = _metrics(tmp_path / "flag")
    assert m["particles"] == 12 and m["prior"] == "angular" and m["frames"] == 5
    assert not (tmp_path / "from-file").exists()
    assert tomllib.loads((tmp_path / "flag" / "config.toml").read_text())["sensor-seed"] == 2


@pytest.mark.parametrize("text, words", [
    ("particle = 30\n", ["unknown key 'particle'", "particles", "sensor-seed"]),
    ("particles = \"many\"\n", ["key 'particles'", "integer", "'many'"]),
    ("particles = 0\n", ["key 'particles'", "at least 1"]),
    ("sigma = \"wide\"\n", ["key 'sigma'", "number"]),
    ("quiet = 1\n", ["key 'quiet'", "true or false"]),
    ("scale = [1.5, true]\n", ["key 'scale' item 1", "string"]),
    ("prior = [\"angular\"]\n", ["key 'prior'", "one value"]),
    ("[track]\nprior = \"angular\"\n", ["key 'track'"]),
    ("prior = \n", ["not a valid TOML file"]),
    ("seed = 1\nseed_x = 2\n", ["unknown key 'seed_x'"]),
    ("sensor-seed = 1\nsensor_seed = 2\n", ["given twice"]),
])
def test_a_bad_file_is_an_error_naming_file_and_key(tmp_path, text, words):
    conf = tmp_path / "bad.toml"
    conf.write_text(text)
    res = runner.invoke(app, ["track", "--config", str(conf), "--out", str(tmp_path / "x")])
    assert res.exit_code == 2, res.output
    assert "error:" in res.output and str(conf) in res.output and "Traceback" not in res.output
    for w in words:
        assert w in res.output
    assert not (tmp_path / "x").exists()


def test_a_missing_file_is_an_error(tmp_path):
    res = runner.invoke(app, ["track", "--config", str(tmp_path / "none.toml"), "--out", str(tmp_path / "x")])
    assert res.exit_code == 2 and "none.toml" in res.output and "cannot read" in res.output


def test_load_config_raises_config_error(tmp_path):
    import typer

    cmd = typer.main.get_command(app).commands["track"]
    conf = tmp_path / "c.toml"
    conf.write_text("tau = 0.3\nbvh = \"clip.bvh\"\n")
    assert load_config(conf, cmd) == {"tau": 0.3, "bvh": "clip.bvh"}
    conf.write_text("tau = true\n")
    with pytest.raises(ConfigError, match="key 'tau'"):
        load_config(conf, cmd)


def test_the_writer_reads_back_exactly():
    values = {"a": "quote \" back\\slash é\nline", "b": 3, "c": -0.1, "d": 1e-300, "e": 2.0 ** 60, "f": True,
              "g": [1, 2], "h": ["x", "y"], "i": float("inf"), "j": 1e16, "k": None}
    back = tomllib.loads(dumps_toml(values, header="a header\nin two lines"))
    assert back == {k: v for k, v in values.items() if v is not None}
    assert all(type(back[k]) is type(v) for k, v in values.items() if v is not None)


def test_sweep_takes_a_config_and_writes_its_own(tmp_path):
    conf = tmp_path / "sweep.toml"
    out = tmp_path / "sw"
    conf.write_text(f'bvh = ["default"]\nout = "{out}"\nprior = "angular"\nparticles = "8"\ntrials = 1\n'
                    'frames = 4\nsim-points = 150\nworkers = 1\nquiet = true\n')
    dry = runner.invoke(app, ["sweep", "--config", str(conf), "--dry-run"])
    assert dry.exit_code == 0, dry.output
    assert dry.output.count("angular") == 1 and "1 runs: 0 done, 1 pending" in dry.output
    res = runner.invoke(app, ["sweep", "--config", str(conf)])
    assert res.exit_code == 0, res.output
    written = tomllib.loads((out / "config.toml").read_text())
    assert (out / "sweep.json").is_file()
    assert written["prior"] == "angular" and written["particles"] == "8" and written["bvh"] == ["default"]
    assert written["sim-points"] == 150 and written["depth-noise-factor"] == 1.0
    assert written["out"] == str(out.resolve()) and written["gt-particles"] == 10000  # defaults too
    # the written file repeats the same sweep: everything is already done
    again = runner.invoke(app, ["sweep", "--config", str(out / "config.toml"), "--dry-run"])
    assert again.exit_code == 0 and "1 runs: 1 done, 0 pending" in again.output, again.output


@pytest.mark.parametrize("text, words", [
    ('priors = "angular"\n', ["key 'priors'", "now 'prior'", "--prior"]),
    ("points = 300\n", ["key 'points'", "now 'sim-points'"]),
    ("depth-noise = 3.0\n", ["key 'depth-noise'", "now 'depth-noise-factor'"]),
    ('prior = "angular,gaussian"\n', ["key 'prior'", "gaussian"]),
    ('particles = "10,0"\n', ["key 'particles'", "[1, 100000]", "got 0"]),
    ('solver = "newton"\n', ["key 'solver'", "lm-fast", "'newton'"]),
    ("workers = 0\n", ["key 'workers'", "at least 1"]),
])
def test_a_sweep_config_of_an_earlier_version_or_with_bad_values_is_refused(tmp_path, text, words):
    conf = tmp_path / "old.toml"
    conf.write_text(f'bvh = ["default"]\nout = "{tmp_path / "sw"}"\n' + text)
    res = runner.invoke(app, ["sweep", "--config", str(conf), "--dry-run"])
    assert res.exit_code == 2, res.output
    assert str(conf) in res.output and "Traceback" not in res.output
    for w in words:
        assert w in res.output, res.output
    assert not (tmp_path / "sw").exists()


def test_a_track_config_with_points_as_a_count_names_sim_points(tmp_path):
    for value in ("1000", '"1000"'):  # an integer, or the string earlier versions wrote
        conf = tmp_path / "old.toml"
        conf.write_text(f"points = {value}\n")
        res = runner.invoke(app, ["track", "--config", str(conf), "--out", str(tmp_path / "run")])
        assert res.exit_code == 2, res.output
        assert "key 'points'" in res.output and "'sim-points'" in res.output, res.output
    assert not (tmp_path / "run").exists()


def test_study_writes_a_config_that_it_reads_back(tmp_path, monkeypatch):
    """``study --config OUT/config.toml`` repeats the study: the keys are the study's options."""
    from artrack.experiments import study as st

    calls = []

    def fake_run_study(base, names, out, **kw):
        calls.append((base, names))
        out.mkdir(parents=True, exist_ok=True)
        return {}

    monkeypatch.setattr(st, "run_study", fake_run_study)
    monkeypatch.setattr("artrack.cli.sweep._figures", lambda spec, out: None)
    monkeypatch.setattr("artrack.viz.study.write_study_figure", lambda specs, out: None)
    clips = []
    for n in ("a", "b"):
        (tmp_path / f"{n}.bvh").write_text("HIERARCHY\n")
        clips.append(str(tmp_path / f"{n}.bvh"))
    out = tmp_path / "study"
    res = runner.invoke(app, ["study", *clips, "-o", str(out), "--conditions", "baseline,15hz", "--prior",
                              "angular", "-n", "4", "-t", "5", "--trials", "1", "-q"])
    assert res.exit_code == 0, res.output
    written = tomllib.loads((out / "config.toml").read_text())
    assert written["conditions"] == "baseline,15hz" and written["prior"] == "angular" and written["frames"] == 5
    res = runner.invoke(app, ["study", "--config", str(out / "config.toml")])
    assert res.exit_code == 0, res.output
    assert calls[0] == calls[1] and calls[0][1] == ("baseline", "15hz")
