"""Hostile and careless point-cloud files (issue 15): each is refused with a PointCloudError naming the file.

Every crafted file is written here. The checks hold before any allocation the
file asks for: a 543-byte ``.npz`` that declares (10¹², 3) float64 must fail in
milliseconds, not try to allocate 21.8 TiB.
"""

from __future__ import annotations

import io
import json
import struct
import zipfile

import numpy as np
import pytest

from artrack.errors import ArtrackError, PointCloudError
from artrack.io import load_point_clouds, save_npz
from artrack.io._npz import read_npz

FRAMES = [np.random.default_rng(0).normal(size=(5, 3)), np.random.default_rng(1).normal(size=(4, 3))]


def _npy_bytes(arr) -> bytes:
    buf = io.BytesIO()
    np.save(buf, arr, allow_pickle=False)
    return buf.getvalue()


def _npz(path, members: dict, compress=zipfile.ZIP_DEFLATED):
    """Write a zip of raw members (bytes), as a crafted .npz."""
    with zipfile.ZipFile(path, "w", compression=compress) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return path


def _good(tmp_path, **kw):
    p = tmp_path / "good.npz"
    save_npz(p, FRAMES, frame_time=0.05, **kw)
    return p


def _refused(path, match=None):
    with pytest.raises(PointCloudError, match=match) as info:
        load_point_clouds(path)
    assert str(path) in str(info.value)
    return str(info.value)


# --------------------------------------------------------------------------- .npz
def test_good_npz_reads(tmp_path):
    seq = load_point_clouds(_good(tmp_path, camera={"position": [0.0, 1.0, 3.0]}))
    assert len(seq) == 2 and seq.frame_time == 0.05
    np.testing.assert_allclose(seq.frames[0], FRAMES[0])


@pytest.mark.parametrize("cut", [0, 10, 100, -30, -1])
def test_truncated_npz(tmp_path, cut):
    raw = _good(tmp_path).read_bytes()
    p = tmp_path / "cut.npz"
    p.write_bytes(raw[:cut])
    _refused(p)


def test_corrupt_npz(tmp_path):
    raw = bytearray(_good(tmp_path).read_bytes())
    raw[60:90] = b"\xff" * 30  # inside the first member's compressed data
    p = tmp_path / "corrupt.npz"
    p.write_bytes(bytes(raw))
    _refused(p)


def test_member_that_is_not_an_array(tmp_path):
    p = _npz(tmp_path / "x.npz", {"points.npy": _npy_bytes(np.zeros((2, 3))), "counts.npy": b"not an array"})
    assert "counts" in _refused(p, "not a NumPy array")
    p = _npz(tmp_path / "y.npz", {"points.npy": _npy_bytes(np.zeros((2, 3))), "readme.txt": b"hello"})
    assert "readme.txt" in _refused(p)


def test_pickled_member_is_refused(tmp_path):
    buf = io.BytesIO()
    np.save(buf, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    p = _npz(tmp_path / "pickle.npz", {"points.npy": buf.getvalue()})
    _refused(p, "Python objects")


def test_declared_shape_larger_than_the_file_is_not_allocated(tmp_path):
    """The 543-byte file of the issue: a header claiming (10¹², 3) float64."""
    header = _npy_bytes(np.zeros((1, 3)))
    fake = header.replace(b"(1, 3)", b"(1000000000000, 3)")
    hlen = struct.unpack("<H", fake[8:10])[0]
    fake = fake[:10 + hlen].ljust(10 + hlen, b" ")  # keep the header, drop the data
    for compress in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
        p = _npz(tmp_path / f"huge{compress}.npz", {"points.npy": fake, "counts.npy": _npy_bytes(np.array([1]))},
                 compress)
        assert p.stat().st_size < 2000
        assert "declares shape (1000000000000, 3)" in _refused(p)


def test_zip_directory_claiming_more_than_deflate_can_hold(tmp_path):
    p = _npz(tmp_path / "a.npz", {"points.npy": _npy_bytes(np.zeros((100, 3)))})
    raw = bytearray(p.read_bytes())
    # the central directory's uncompressed size of the member: claim 2 GiB
    cd = raw.rfind(b"PK\x01\x02")
    raw[cd + 24:cd + 28] = struct.pack("<I", 2 ** 31)
    p.write_bytes(bytes(raw))
    _refused(p)


def test_frame_time_as_an_array(tmp_path):
    members = {"points.npy": _npy_bytes(np.zeros((2, 3))), "counts.npy": _npy_bytes(np.array([2])),
               "frame_time.npy": _npy_bytes(np.array([0.1, 0.2]))}
    assert "frame_time" in _refused(_npz(tmp_path / "ft.npz", members))


@pytest.mark.parametrize("ft", [0.0, -1.0, np.nan, np.inf, 1e9])
def test_bad_frame_time_values(tmp_path, ft):
    members = {"points.npy": _npy_bytes(np.zeros((2, 3))), "counts.npy": _npy_bytes(np.array([2])),
               "frame_time.npy": _npy_bytes(np.float64(ft))}
    _refused(_npz(tmp_path / "ft.npz", members), "frame_time")


@pytest.mark.parametrize("camera, what", [
    ({"position": [float("nan"), 0.0, 3.0]}, "finite"),
    ({"position": [0, 1]}, "3 numbers"),
    ({"position": "here"}, "3 numbers"),
    ({"position": [0, 0, 3], "rotation": [[1, 0, 0], [0, 2, 0], [0, 0, 1]]}, "not a rotation"),
    ([1, 2, 3], "JSON object"),
    ("just a string", "JSON object"),
])
def test_bad_camera_records(tmp_path, camera, what):
    members = {"points.npy": _npy_bytes(np.zeros((2, 3))), "counts.npy": _npy_bytes(np.array([2])),
               "camera.npy": _npy_bytes(np.array(json.dumps(camera)))}
    _refused(_npz(tmp_path / "cam.npz", members), what)


def test_nan_points_are_still_dropped(tmp_path):
    frames = [np.array([[0.0, 0, 1], [np.nan, 0, 1]]), np.zeros((1, 3))]
    members = {"points.npy": _npy_bytes(np.concatenate(frames)), "counts.npy": _npy_bytes(np.array([2, 1]))}
    seq = load_point_clouds(_npz(tmp_path / "nan.npz", members))
    assert [len(f) for f in seq] == [1, 1]


@pytest.mark.parametrize("members, what", [
    ({"points.npy": np.zeros((2, 3), complex), "counts.npy": np.array([2])}, "real numbers"),
    ({"points.npy": np.array(["a", "b"]), "counts.npy": np.array([2])}, "real numbers"),
    ({"points.npy": np.zeros((2, 3)), "counts.npy": np.array([3])}, "sum to"),
    ({"points.npy": np.zeros((2, 3)), "counts.npy": np.array([2]), "truth.npy": np.zeros((2, 4, 3))}, "truth"),
    ({"points.npy": np.zeros((2, 3)), "counts.npy": np.array([2]), "truth.npy": np.full((1, 2, 3), np.nan)},
     "non-finite"),
    ({"points.npy": np.zeros((2, 3)), "counts.npy": np.array([2]), "meta.npy": np.array("[1]")}, "meta"),
    ({"points.npy": np.zeros((2, 3)), "counts.npy": np.array([2]), "camera.npy": np.array("{bad")}, "camera"),
])
def test_bad_members(tmp_path, members, what):
    p = _npz(tmp_path / "m.npz", {k: _npy_bytes(v) for k, v in members.items()})
    _refused(p, what)


def test_read_npz_names_the_error_class(tmp_path):
    from artrack.errors import RunDirError

    p = tmp_path / "x.npz"
    p.write_bytes(b"PK\x03\x04garbage")
    with pytest.raises(RunDirError, match="x.npz"):
        read_npz(p, RunDirError)


# --------------------------------------------------------------------------- .npy frames
def test_npy_frame_declaring_more_than_the_file(tmp_path):
    d = tmp_path / "frames"
    d.mkdir()
    raw = _npy_bytes(np.zeros((2, 3)))
    (d / "f0.npy").write_bytes(raw.replace(b"(2, 3)", b"(9999999999, 3)")[:len(raw) - 48])
    assert "f0.npy" in _refused(d, "declares")


# --------------------------------------------------------------------------- PLY
def _ply(tmp_path, header_lines, body=b"", name="f0.ply"):
    d = tmp_path / "ply"
    d.mkdir(exist_ok=True)
    p = d / name
    p.write_bytes(("\n".join(["ply", *header_lines, "end_header"]) + "\n").encode() + body)
    return p


XYZ = ["property float x", "property float y", "property float z"]


@pytest.mark.parametrize("lines, body, what", [
    (["format ascii 1.0", "element vertex 1", "property", *XYZ], b"0 0 0\n", r":4: unsupported PLY property"),
    (["format ascii 1.0", "element vertex -5", *XYZ], b"", r":3: .*non-negative"),
    (["format ascii 1.0", "element vertex many", *XYZ], b"", r":3: .*integer, got 'many'"),
    (["format ascii 1.0", "element vertex 1000000000000", *XYZ], b"0 0 0\n", "fewer than"),
    (["format binary_little_endian 1.0", "element vertex 1000000000000", *XYZ], b"\0" * 12, "fewer than"),
    (["format ascii 1.0", "element vertex", *XYZ], b"", "element NAME COUNT"),
    (["format ascii 1.0", "property float x", "element vertex 1"], b"", "before any element"),
    (["format ascii 1.0", "element vertex 2", *XYZ], b"0 0 0\n1 1\n", "malformed"),
    (["format ascii 1.0", "element vertex 1", *XYZ], b"0 0 inf\n", "infinite"),
    (["format ascii 1.0", "element vertex 1", "property float x", "property float y"], b"0 0\n", "x, y, z"),
    (["format ascii 1.0", "element vertex 1", *XYZ, "banana"], b"0 0 0\n", "unknown PLY header line"),
    (["format zip 1.0", "element vertex 1", *XYZ], b"", "unsupported PLY format"),
    (["element vertex 1", *XYZ], b"", "unsupported PLY format"),
])
def test_bad_ply(tmp_path, lines, body, what):
    p = _ply(tmp_path, lines, body)
    msg = _refused(p.parent, what)
    assert str(p) in msg


def test_good_ascii_and_binary_ply(tmp_path):
    from artrack.io import write_ply

    d = tmp_path / "ok"
    d.mkdir()
    write_ply(d / "f0.ply", FRAMES[0], binary=False)
    write_ply(d / "f1.ply", FRAMES[1], binary=True)
    seq = load_point_clouds(d)
    np.testing.assert_allclose(seq.frames[1], FRAMES[1], atol=1e-6)
    assert sorted(p.name for p in d.iterdir()) == ["f0.ply", "f1.ply"]  # atomic writes leave no temporary file


# --------------------------------------------------------------------------- depth images + intrinsics
def _depth_dir(tmp_path, intrinsics):
    import imageio.v3 as iio

    d = tmp_path / "depth"
    d.mkdir(exist_ok=True)
    img = np.zeros((4, 5), np.uint16)
    img[1, 2] = 1500
    iio.imwrite(d / "d0.png", img)
    iio.imwrite(d / "d1.png", img)
    text = intrinsics if isinstance(intrinsics, str) else json.dumps(intrinsics)
    (d / "intrinsics.json").write_text(text)
    return d


GOOD = {"fx": 500.0, "fy": 500.0, "cx": 2.0, "cy": 1.5}


def test_good_intrinsics(tmp_path):
    seq = load_point_clouds(_depth_dir(tmp_path, {**GOOD, "rotation": np.eye(3).tolist(), "position": [0, 1, 0]}))
    np.testing.assert_allclose(seq.frames[0], [[0.0, 1.0 - 0.0015, 1.5]], atol=1e-9)


@pytest.mark.parametrize("intr, what", [
    ('"a string"', "JSON object"),
    ("42", "JSON object"),
    ("[1, 2]", "JSON object"),
    ("{not json", "not valid JSON"),
    ({"fx": 500, "fy": 500, "cx": 2}, "lack"),
    ({**GOOD, "fx": True}, "'fx' must be a finite number"),
    ({**GOOD, "fy": "500"}, "'fy' must be a finite number"),
    ({**GOOD, "cx": None}, "'cx' must be a finite number"),
    ({**GOOD, "fx": -1}, "positive"),
    ({**GOOD, "depth_scale": 0}, "depth_scale"),
    ({**GOOD, "depth_scale": -0.001}, "depth_scale"),
    ({**GOOD, "position": [float("nan"), 0, 0]}, "finite"),
    ({**GOOD, "position": [0, 0]}, "3 numbers"),
    ({**GOOD, "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 2]]}, "not a rotation"),
    ({**GOOD, "rotation": [[-1, 0, 0], [0, 1, 0], [0, 0, 1]]}, "not a rotation"),
    ({**GOOD, "rotation": [[1, 0], [0, 1]]}, "3×3"),
])
def test_bad_intrinsics(tmp_path, intr, what):
    d = _depth_dir(tmp_path, intr)
    msg = _refused(d, what)
    assert "intrinsics.json" in msg


def test_nan_in_json_is_not_a_number(tmp_path):
    d = _depth_dir(tmp_path, '{"fx": NaN, "fy": 500, "cx": 1, "cy": 1}')
    _refused(d, "finite")


def test_every_error_is_an_artrack_error():
    assert issubclass(PointCloudError, ArtrackError) and issubclass(PointCloudError, ValueError)


def test_arrays_larger_than_the_memory_limit_are_refused(tmp_path):
    p = _good(tmp_path)
    with pytest.raises(PointCloudError, match="more than the 100 bytes of memory available"):
        read_npz(p, max_bytes=100)
