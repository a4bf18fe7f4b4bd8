import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack.io import PointCloudError, load_point_clouds, save_npz, write_ply
from artrack.io.pointclouds import natural_key, pack_frames, unpack_frames


@settings(max_examples=60, deadline=None)
@given(sizes=st.lists(st.integers(0, 7), max_size=12), seed=st.integers(0, 2 ** 31))
def test_pack_then_unpack_gives_the_frames_back(sizes, seed):
    rng = np.random.default_rng(seed)
    frames = [rng.normal(size=(k, 3)) for k in sizes]
    pts, counts = pack_frames(frames)
    assert pts.shape == (sum(sizes), 3) and counts.tolist() == sizes
    back = unpack_frames(pts, counts)
    assert len(back) == len(frames)
    for a, b in zip(back, frames):
        assert np.array_equal(a, b)


def test_unpack_rejects_counts_that_do_not_match():
    pts = np.zeros((5, 3))
    with pytest.raises(ValueError, match=r"sum to the 5 points, got 2 counts summing to 4"):
        unpack_frames(pts, np.array([2, 2]))
    with pytest.raises(ValueError, match="non-negative"):
        unpack_frames(pts, np.array([6, -1]))
    with pytest.raises(ValueError, match="1-D array of integers"):
        unpack_frames(pts, np.array([2.5, 2.5]))
    with pytest.raises(ValueError, match=r"\(M, 3\)"):
        unpack_frames(np.zeros((5, 2)), np.array([5]))


def test_npz_with_wrong_counts_names_the_file(tmp_path):
    np.savez(tmp_path / "bad.npz", points=np.zeros((5, 3)), counts=np.array([3, 3]))
    with pytest.raises(PointCloudError, match=r"bad\.npz: counts must be non-negative and sum to the 5 points"):
        load_point_clouds(tmp_path / "bad.npz")


def test_npz_round_trip(tmp_path):
    frames = [np.random.default_rng(0).normal(size=(5, 3)), np.zeros((0, 3)), np.ones((2, 3))]
    save_npz(tmp_path / "a.npz", frames, camera={"position": [0, 1, 3]}, truth=np.zeros((3, 4, 3)),
             truth_names=list("abcd"), frame_time=0.1)
    s = load_point_clouds(tmp_path / "a.npz")
    assert len(s) == 3 and s.counts.tolist() == [5, 0, 2]
    np.testing.assert_allclose(s[0], frames[0])
    assert s.frame_time == 0.1 and s.truth_names == tuple("abcd")
    np.testing.assert_allclose(s.camera_centre, [0, 1, 3])
    c = load_point_clouds(tmp_path / "a.npz", crop=([-10, -10, -10], [0.5, 0.5, 0.5]))
    assert len(c[2]) == 0


def test_folder_of_ply_and_npy_natural_order_nan_dropped(tmp_path):
    d = tmp_path / "ply"
    d.mkdir()
    for i in (10, 2, 1):
        write_ply(d / f"frame{i}.ply", np.full((i, 3), float(i)), binary=(i != 2))
    s = load_point_clouds(d)
    assert s.counts.tolist() == [1, 2, 10]
    assert s[1][0, 0] == 2.0
    e = tmp_path / "npy"
    e.mkdir()
    np.save(e / "f1.npy", np.array([[0, 0, 0], [np.nan, 1, 1.0]]))
    assert load_point_clouds(e).counts.tolist() == [1]


def test_bad_files_name_the_file(tmp_path):
    (tmp_path / "bad").mkdir()
    np.save(tmp_path / "bad" / "f1.npy", np.zeros((4, 2)))
    with pytest.raises(PointCloudError, match=r"f1\.npy.*shape"):
        load_point_clouds(tmp_path / "bad")
    (tmp_path / "inf").mkdir()
    np.save(tmp_path / "inf" / "f1.npy", np.array([[np.inf, 0, 0]]))
    with pytest.raises(PointCloudError, match=r"f1\.npy.*infinite"):
        load_point_clouds(tmp_path / "inf")
    (tmp_path / "x.ply").write_bytes(b"hello")
    with pytest.raises(PointCloudError, match=r"x\.ply"):
        load_point_clouds(tmp_path / "x.ply")
    with pytest.raises(PointCloudError, match="no such"):
        load_point_clouds(tmp_path / "missing.npz")


def test_depth_images(tmp_path):
    import imageio.v3 as iio
    img = np.zeros((4, 6), dtype=np.uint16)
    img[2, 3] = 2000  # 2 m at the principal point
    img[0, 0] = 1000
    iio.imwrite(tmp_path / "d1.png", img)
    (tmp_path / "intrinsics.json").write_text(json.dumps(dict(fx=100.0, fy=100.0, cx=3.0, cy=2.0)))
    s = load_point_clouds(tmp_path)
    assert s.counts.tolist() == [2]
    np.testing.assert_allclose(sorted(s[0].tolist()), sorted([[0, 0, 2.0], [-0.03, -0.02, 1.0]]))
    (tmp_path / "intrinsics.json").write_text("{")
    with pytest.raises(PointCloudError, match="intrinsics.json"):
        load_point_clouds(tmp_path)


def test_natural_key():
    assert sorted(["f10", "f2", "f1"], key=natural_key) == ["f1", "f2", "f10"]
