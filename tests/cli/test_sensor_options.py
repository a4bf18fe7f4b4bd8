"""``artrack track --fps / --crop / --follow / --idle``: checked before any work; --fps and --crop reach the run."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from artrack.cli.app import app

runner = CliRunner()


@pytest.mark.parametrize("box, match", [
    ("1,0,0,1,0,1", "XMIN 1 must be below XMAX 0"), ("0,1,0,1,2,2", "ZMIN 2 must be below ZMAX 2"),
    ("0,1,0,1", "takes 6 comma-separated numbers"), ("a,b,c,d,e,f", "takes numbers"), ("0,1,0,1,0,inf", "finite"),
])
def test_a_bad_crop_box_exits_2_naming_the_option(tmp_path, box, match):
    np.save(tmp_path / "f.npy", np.zeros((3, 3)))
    r = runner.invoke(app, ["track", "--points", str(tmp_path / "f.npy"), "--crop", box, "--out", str(tmp_path / "o")])
    assert r.exit_code == 2
    assert "--crop" in r.output and match in " ".join(r.output.split())
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("args, match", [
    (["CLIP.bvh", "--fps", "15"], "--fps is for recorded points"),
    (["CLIP.bvh", "--crop", "0,1,0,1,0,1"], "--crop is for recorded points"),
    (["--points", "F", "--idle", "3"], "--idle is for --follow"),
    (["--points", "F", "--follow"], "is not a folder"),
    (["--points", "D", "--follow", "--init", "CLIP.bvh"], "--init is not taken with --follow"),
])
def test_sensor_option_combinations_are_refused(tmp_path, args, match):
    (tmp_path / "CLIP.bvh").write_text("HIERARCHY\n")
    np.save(tmp_path / "F.npy", np.zeros((3, 3)))
    (tmp_path / "D").mkdir()
    names = {"CLIP.bvh": str(tmp_path / "CLIP.bvh"), "F": str(tmp_path / "F.npy"), "D": str(tmp_path / "D")}
    r = runner.invoke(app, ["track", *[names.get(a, a) for a in args], "--out", str(tmp_path / "o")])
    assert r.exit_code == 2, r.output
    assert match in " ".join(r.output.split())


def test_a_pcd_folder_tracked_with_fps_and_crop(tmp_path):
    from artrack.experiments.strangers import simulate_stranger
    from artrack.io.pcd import write_pcd

    s = simulate_stranger(None, frames=4, cameras=3)
    folder = tmp_path / "pcd"
    folder.mkdir()
    far = np.array([[20.0, 0.0, 20.0], [-20.0, 1.0, 5.0]])  # outside the crop box: dropped before anything else
    for t, c in enumerate(s["clouds"]):
        write_pcd(folder / f"frame{t}.pcd", np.concatenate([c, far]), "binary" if t % 2 else "ascii")
    out = tmp_path / "run"
    r = runner.invoke(app, ["track", "--points", str(folder), "--fps", "15", "--crop", "-10,10,-10,10,-10,10",
                            "-n", "30", "--max-points", "500", "--out", str(out), "-q"])
    assert r.exit_code == 0, r.output
    m = json.loads((out / "metrics.json").read_text())
    assert m["frame_time"] == 1 / 15 and m["frames"] == 4
    with np.load(out / "estimate.npz") as z:
        assert float(z["frame_time"]) == 1 / 15
