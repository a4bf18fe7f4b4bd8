"""``artrack track --points ... --person``: two people in the clouds, each tracked on their own points."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from artrack.cli import app

from ..conftest import needs_data

runner = CliRunner()
FRAMES = 6
SCALES = (1.0, 1.1)     # the left person and the (taller, larger) right one
SHIFTS = (-1.0, 1.0)    # metres along x
_CACHE = {}


def _two_people(data_dir, tmp_path_factory):
    """A folder of .npy frames, each the fused clouds (four cameras each) of two simulated strangers of the
    same clip side by side, and their true roots (pelvis) at frame 0."""
    if "folder" not in _CACHE:
        from artrack.core.humans import ground_truth_positions
        from artrack.experiments.strangers import simulate_stranger
        from artrack.tracking.clip import prepare_clip

        bvh = data_dir / "bandai" / "bye_normal_001.bvh"
        people = [simulate_stranger(bvh, scale=s, turn_deg=180.0, shift=(x, 0.0, 0.0), frames=FRAMES, cameras=4,
                                    sensor_seed=i) for i, (s, x) in enumerate(zip(SCALES, SHIFTS))]
        folder = tmp_path_factory.mktemp("two_people")
        for t in range(FRAMES):
            np.save(folder / f"frame_{t:03d}.npy", np.concatenate([p["clouds"][t] for p in people]))
        clip = prepare_clip(bvh, FRAMES, simulate=False)
        root = ground_truth_positions(clip.recorded, clip.model)[0, 0]  # turned about the vertical through it
        _CACHE["folder"] = folder
        _CACHE["roots"] = [np.array([root[0] + x, root[1] * s, root[2]]) for s, x in zip(SCALES, SHIFTS)]
    return _CACHE["folder"], _CACHE["roots"]


@needs_data
@pytest.mark.parametrize("person", [0, 1])
def test_each_of_two_people_is_tracked_on_their_own_points(data_dir, tmp_path, tmp_path_factory, person):
    folder, roots = _two_people(data_dir, tmp_path_factory)
    out = tmp_path / "run"
    r = runner.invoke(app, ["track", "--points", str(folder), "--person", str(person), "-t", str(FRAMES),
                            "-n", "60", "--max-points", "1000", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert f"2 people in the clouds; tracking person {person} (by index, at" in r.output
    assert "--person" in r.output  # the hint: another person can be chosen
    m = json.loads((out / "metrics.json").read_text())
    people = m["people"]
    assert people["count"] == 2 and people["tracked"] == person and people["rule"] == "index"
    assert [p["index"] for p in people["people"]] == [0, 1]
    for p, root in zip(people["people"], roots):  # numbered from the left (no camera: along x)
        assert np.linalg.norm(np.subtract(p["centroid_m"], root)[[0, 2]]) < 0.25
    assert people["frames_cut"] == FRAMES  # the other person's points were dropped from every frame
    est = np.load(out / "estimate.npz")
    assert np.linalg.norm(est["positions"][0, 0] - roots[person]) < 0.15  # the root at frame 0
    # the fit is measured on this person's points only: most are near the skin (with the other's counted,
    # half the points are a metre and more away)
    assert m["fit_share"] > 0.7


@needs_data
def test_a_person_beyond_those_found_is_a_clear_error(data_dir, tmp_path, tmp_path_factory):
    folder, _ = _two_people(data_dir, tmp_path_factory)
    r = runner.invoke(app, ["track", "--points", str(folder), "--person", "2", "-t", "3", "-n", "20",
                            "--out", str(tmp_path / "run")])
    assert r.exit_code == 2
    assert "person 2 asked for; the clouds hold 2 people" in r.output


def test_person_is_refused_where_there_is_no_choice(tmp_path):
    bvh = tmp_path / "clip.bvh"
    bvh.write_text("HIERARCHY\n")
    r = runner.invoke(app, ["track", str(bvh), "--person", "1", "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "--person is for recorded point clouds" in r.output
    pts = tmp_path / "p.npy"
    np.save(pts, np.zeros((100, 3)))
    r = runner.invoke(app, ["track", "--points", str(pts), "--init", str(bvh), "--person", "nearest",
                            "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "--person is for --points without --init" in r.output
    r = runner.invoke(app, ["track", "--points", str(pts), "--person", "tallest", "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "--person" in r.output
