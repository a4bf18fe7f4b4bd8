"""``load_point_clouds(..., crop=, fps=)``: the crop box (exact counts) and the frame rate of files without time stamps."""

from __future__ import annotations

import numpy as np
import pytest

from artrack.errors import PointCloudError
from artrack.io.pcd import write_pcd
from artrack.io.pointclouds import load_point_clouds, save_npz


def _grid():
    """The 5 × 5 × 5 points of {0, 0.25, ..., 1}³ metres."""
    a = np.linspace(0.0, 1.0, 5)
    return np.stack(np.meshgrid(a, a, a, indexing="ij"), axis=-1).reshape(-1, 3)


@pytest.mark.parametrize("suffix", [".npy", ".pcd"])
def test_crop_keeps_exactly_the_points_inside_the_box(tmp_path, suffix):
    folder = tmp_path / "frames"
    folder.mkdir()
    P = _grid()
    for t in range(2):
        if suffix == ".npy":
            np.save(folder / f"f{t}.npy", P + [t, 0.0, 0.0])
        else:
            write_pcd(folder / f"f{t}.pcd", P + [t, 0.0, 0.0])
    # x in [0.25, 1.0] (4 values; frame 1 shifted by 1 m: x = 1.0 only), y in [0, 0.5] (3), z in [0.5, 0.75] (2)
    seq = load_point_clouds(folder, crop=((0.25, 0.0, 0.5), (1.0, 0.5, 0.75)))
    assert [len(f) for f in seq] == [4 * 3 * 2, 1 * 3 * 2]
    assert np.all(seq[0][:, 0] >= 0.25) and np.all(seq[0][:, 2] <= 0.75)
    whole = load_point_clouds(folder)
    assert [len(f) for f in whole] == [125, 125]


def test_crop_on_npz_and_single_files(tmp_path):
    f = tmp_path / "c.npz"
    save_npz(f, [_grid(), _grid()[:10]])
    seq = load_point_clouds(f, crop=((-1, -1, -1), (0.1, 2, 2)))  # x = 0 only: 25 points, and 10 of the first 10
    assert [len(x) for x in seq] == [25, 10]
    np.save(tmp_path / "one.npy", _grid())
    assert len(load_point_clouds(tmp_path / "one.npy", crop=((0, 0, 0), (0, 0, 0)))[0]) == 1


def test_fps_sets_the_frame_time_of_files_without_time_stamps(tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    for t in range(3):
        np.save(folder / f"f{t}.npy", _grid())
    assert load_point_clouds(folder).frame_time == pytest.approx(1 / 30)
    assert load_point_clouds(folder, fps=15).frame_time == 1 / 15
    assert load_point_clouds(folder / "f0.npy", fps=60).frame_time == 1 / 60
    f = tmp_path / "c.npz"
    save_npz(f, [_grid()] * 2, frame_time=0.1)
    assert load_point_clouds(f).frame_time == 0.1
    assert load_point_clouds(f, fps=25).frame_time == 1 / 25  # the declared frame time is overridden


@pytest.mark.parametrize("kw, match", [
    (dict(fps=0), "fps must be a positive number"), (dict(fps=float("nan")), "fps must be a positive number"),
    (dict(fps="fast"), "fps must be a number"), (dict(crop=((1, 0, 0), (0, 1, 1))), "lower corner"),
    (dict(crop=((np.nan, 0, 0), (1, 1, 1))), "must be numbers"), (dict(crop=(1, 2)), "crop must be"),
])
def test_bad_fps_and_crop_are_clear_errors(tmp_path, kw, match):
    np.save(tmp_path / "f.npy", _grid())
    with pytest.raises(PointCloudError, match=match):
        load_point_clouds(tmp_path / "f.npy", **kw)
