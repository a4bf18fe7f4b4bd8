"""``artrack track --points FILE`` with no --init: the stranger path, end to end."""

import json

import numpy as np
from typer.testing import CliRunner

from artrack.cli.app import app
from artrack.io.pointclouds import save_npz

from ..conftest import needs_data

runner = CliRunner()


@needs_data
def test_track_points_without_init(data_dir, tmp_path):
    from artrack.experiments.strangers import simulate_stranger

    s = simulate_stranger(data_dir / "bandai" / "wave-both-hands_normal_001.bvh", scale=0.9, turn_deg=60,
                          frames=4, cameras=3)
    f = tmp_path / "fused.npz"
    save_npz(f, s["clouds"])  # fused clouds: no camera in the file
    out = tmp_path / "run"
    r = runner.invoke(app, ["track", "--points", str(f), "-n", "60", "--out", str(out), "--max-points", "800"])
    assert r.exit_code == 0, r.output
    assert "initialised: height" in r.output and "fit: points within 3 cm" in r.output
    m = json.loads((out / "metrics.json").read_text())
    assert m["skin"] == "full" and m["initialisation"]["up_axis"] == "y"
    assert m["initialisation"]["max_points"] == 800 and len(m["fit_share_per_frame"]) == 3
    with np.load(out / "estimate.npz") as z:
        assert z["fit_share"].shape == (3,) and z["lost"].dtype == bool


def test_track_points_without_a_person_is_a_clear_error(tmp_path):
    rng = np.random.default_rng(0)
    wall = np.stack([rng.uniform(0, 1.5, 800), rng.uniform(0, 2.0, 800), rng.normal(0, 0.01, 800)], axis=1)
    f = tmp_path / "wall.npz"
    save_npz(f, [wall, wall])
    r = runner.invoke(app, ["track", "--points", str(f), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2
    assert "error:" in r.output and "wall.npz (frame 0)" in r.output and "person" in r.output
    empty = tmp_path / "empty.npz"
    save_npz(empty, [np.zeros((0, 3)), wall])
    r = runner.invoke(app, ["track", "--points", str(empty), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "empty.npz (frame 0): the frame is empty" in r.output
