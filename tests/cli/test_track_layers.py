"""``artrack track --layers K``: the annealed layers from the command line, recorded in the run folder."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from artrack.cli import app

runner = CliRunner()


def test_layers_are_tracked_recorded_and_repeatable(data_dir, tmp_path):
    clip = str(data_dir / "bandai" / "wave-left-hand_normal_001.bvh")
    run = tmp_path / "run"
    r = runner.invoke(app, ["track", clip, "-n", "12", "-t", "3", "--sim-points", "200", "--prior", "angular",
                            "--layers", "2", "-q", "-o", str(run)])
    assert r.exit_code == 0, r.output
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["config"]["layers"] == 2 and metrics["tracked_frames"] == 2
    assert "layers = 2" in (run / "config.toml").read_text()
    again = tmp_path / "again"
    r = runner.invoke(app, ["track", "--config", str(run / "config.toml"), "-o", str(again), "-q"])
    assert r.exit_code == 0, r.output
    assert json.loads((again / "metrics.json").read_text())["error_m"] == metrics["error_m"]


def test_a_bad_layer_count_is_a_clean_error(data_dir, tmp_path):
    clip = str(data_dir / "bandai" / "wave-left-hand_normal_001.bvh")
    r = runner.invoke(app, ["track", clip, "-n", "8", "-t", "3", "--layers", "0", "-q", "-o", str(tmp_path / "x")])
    assert r.exit_code == 2 and "--layers" in r.output and "Traceback" not in r.output


def test_a_bvh_clip_is_tracked_with_three_layers_by_default(data_dir, tmp_path):
    from artrack.tracking.config import USER_LAYERS as SIMULATED_LAYERS

    clip = str(data_dir / "bandai" / "wave-left-hand_normal_001.bvh")
    run = tmp_path / "run"
    r = runner.invoke(app, ["track", clip, "-n", "8", "-t", "3", "--sim-points", "200", "--prior", "angular", "-q",
                            "-o", str(run)])
    assert r.exit_code == 0, r.output
    metrics = json.loads((run / "metrics.json").read_text())
    assert SIMULATED_LAYERS == 3 and metrics["config"]["layers"] == 3
    assert metrics["config"]["start_velocity"] is True
    assert metrics["config"]["anneal_partitioned"] is False
    assert metrics["config"]["recovery"] is True and 0 <= metrics["recovered_frames"] <= 3
    assert metrics["regime"]["regime"] == "standing"  # the bundled two regimes: a person waving stands


def test_partitioned_layers_from_the_command_line(data_dir, tmp_path):
    clip = str(data_dir / "bandai" / "wave-left-hand_normal_001.bvh")
    run = tmp_path / "run"
    r = runner.invoke(app, ["track", clip, "-n", "8", "-t", "3", "--sim-points", "200", "--prior", "angular", "-q",
                            "--partitioned", "-o", str(run)])
    assert r.exit_code == 0, r.output
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["config"]["anneal_partitioned"] is True and metrics["config"]["layers"] == 3


def test_the_rays_are_weighed_by_the_cameras_noise_by_default_and_can_be_switched_off(data_dir, tmp_path):
    """The library prior (the default for a BVH clip) weighs each point along its ray by the simulated
    camera's depth noise; --rays off is the paper's distance; --depth-noise is for recorded points."""
    from artrack.simulation.sensor import StereoCamera

    clip = str(data_dir / "bandai" / "wave-left-hand_normal_001.bvh")
    got = {}
    for rays in ("auto", "off"):
        run = tmp_path / rays
        r = runner.invoke(app, ["track", clip, "-n", "8", "-t", "3", "--sim-points", "200", "--rays", rays, "-q",
                                "-o", str(run)])
        assert r.exit_code == 0, r.output
        got[rays] = json.loads((run / "metrics.json").read_text())
    assert got["auto"]["depth_noise_per_m"] == StereoCamera().depth_noise
    assert got["off"]["depth_noise_per_m"] == 0.0 and got["off"]["config"]["rays"] == "off"
    r = runner.invoke(app, ["track", clip, "-n", "8", "-t", "3", "--depth-noise", "0.002", "-q",
                            "-o", str(tmp_path / "x")])
    assert r.exit_code == 2 and "--depth-noise" in r.output and "Traceback" not in r.output
    r = runner.invoke(app, ["track", clip, "-n", "8", "-t", "3", "--rays", "never", "-q", "-o", str(tmp_path / "y")])
    assert r.exit_code == 2 and "rays" in r.output and "Traceback" not in r.output
