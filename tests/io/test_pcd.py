"""PCD files (the Point Cloud Library's format): ASCII, binary, binary_compressed; malformed ones named."""

from __future__ import annotations

import os
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack.errors import PointCloudError
from artrack.io.pcd import lzf_decompress, parse_pcd, write_pcd
from artrack.io.pointclouds import load_point_clouds, read_pcd


def _header(fields, sizes, types, counts, n, data, height=1):
    return (f"# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS {' '.join(fields)}\n"
            f"SIZE {' '.join(map(str, sizes))}\nTYPE {' '.join(types)}\nCOUNT {' '.join(map(str, counts))}\n"
            f"WIDTH {n // height}\nHEIGHT {height}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n").encode()


def _lzf_literals(data: bytes) -> bytes:
    """A valid LZF stream of ``data`` made of literal runs only (at most 32 bytes a run)."""
    out = bytearray()
    for i in range(0, len(data), 32):
        chunk = data[i:i + 32]
        out.append(len(chunk) - 1)
        out += chunk
    return bytes(out)


# the points of the files below: x y z with an rgb, a 2-element "normal" field and a padding field around them
XYZ = np.array([[0.5, -1.25, 2.0], [1.0, 0.0, 3.5], [np.nan, np.nan, np.nan], [-0.75, 1.5, 2.25]])
KEPT = XYZ[[0, 1, 3]]


def _records():
    dt = np.dtype([("rgb", "<u4"), ("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("n", "<f4", (2,)), ("_", "<u1")])
    rec = np.zeros(len(XYZ), dtype=dt)
    rec["rgb"] = [0xFF0000, 0x00FF00, 0x0000FF, 0xFFFFFF]
    rec["x"], rec["y"], rec["z"] = XYZ.T
    rec["n"] = [[0.1, 0.2]] * len(XYZ)
    return rec


FIELDS = (["rgb", "x", "y", "z", "n", "_"], [4, 4, 4, 4, 4, 1], ["U", "F", "F", "F", "F", "U"], [1, 1, 1, 1, 2, 1])


def test_ascii_pcd_keeps_xyz_and_drops_nan_points(tmp_path):
    body = ("16711680 0.5 -1.25 2 0.1 0.2 0\n65280 1 0 3.5 0.1 0.2 0\n255 nan nan nan 0.1 0.2 0\n"
            "16777215 -0.75 1.5 2.25 0.1 0.2 0\n")
    f = tmp_path / "cloud.pcd"
    f.write_bytes(_header(*FIELDS, 4, "ascii") + body.encode())
    np.testing.assert_array_equal(read_pcd(f), KEPT)


def test_binary_pcd_organised(tmp_path):
    f = tmp_path / "cloud.pcd"
    f.write_bytes(_header(*FIELDS, 4, "binary", height=2) + _records().tobytes())
    np.testing.assert_array_equal(read_pcd(f), KEPT)


def test_binary_compressed_pcd(tmp_path):
    rec = _records()
    plain = b"".join(np.ascontiguousarray(rec[name]).tobytes() for name in rec.dtype.names)  # field after field
    f = tmp_path / "cloud.pcd"
    packed = _lzf_literals(plain)
    f.write_bytes(_header(*FIELDS, 4, "binary_compressed") + struct.pack("<II", len(packed), len(plain)) + packed)
    np.testing.assert_array_equal(read_pcd(f), KEPT)


def test_lzf_back_references():
    # "abc", then 6 bytes from 3 back (overlapping: abcabc), then "X", then 10 bytes from 7 back (long form)
    stream = bytes([2]) + b"abc" + bytes([4 << 5, 2]) + bytes([0]) + b"X" + bytes([7 << 5, 10 - 9, 6])
    assert lzf_decompress(stream, 20) == b"abcabcabcX" + b"abcabcXabc"
    with pytest.raises(PointCloudError, match="before the start"):
        lzf_decompress(bytes([1 << 5, 9]), 3)
    with pytest.raises(PointCloudError, match="passes the end"):
        lzf_decompress(bytes([5]) + b"ab", 6)
    with pytest.raises(PointCloudError, match="expands to 3 bytes"):
        lzf_decompress(bytes([2]) + b"abc", 4)


@pytest.mark.parametrize("encoding", ["ascii", "binary"])
def test_write_pcd_round_trip_and_folders(tmp_path, encoding):
    rng = np.random.default_rng(0)
    clouds = [rng.normal(size=(k, 3)).astype(np.float32).astype(np.float64) for k in (5, 0, 7)]
    folder = tmp_path / "frames"
    folder.mkdir()
    for t, c in enumerate(clouds):
        write_pcd(folder / f"f{t * 5}.pcd", c, encoding)  # f0, f5, f10: natural order
    seq = load_point_clouds(folder)
    assert [len(f) for f in seq] == [5, 0, 7]
    for got, want in zip(seq, clouds):
        np.testing.assert_allclose(got, want, rtol=0, atol=0 if encoding == "binary" else 1e-7)
    one = load_point_clouds(folder / "f10.pcd")
    assert len(one) == 1 and one[0].shape == (7, 3)


def _bad(tmp_path, data: bytes, match: str):
    f = tmp_path / "bad.pcd"
    f.write_bytes(data)
    with pytest.raises(PointCloudError, match=match) as err:
        read_pcd(f)
    assert str(f) in str(err.value)


XYZ3 = (["x", "y", "z"], [4, 4, 4], ["F", "F", "F"], [1, 1, 1])


@pytest.mark.parametrize("header, match", [
    (b"VERSION 0.7\nFIELDS x y z\n", "no DATA line before its points .line 3"),
    (b"VERSION 0.7\nCOLOR red\nDATA ascii\n", "line 2: unknown entry 'COLOR'"),
    (b"FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n", "line 2: SIZE has 2 value.s., expected 3"),
    (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F\nWIDTH 1\nDATA ascii\n", "TYPE has 2 value.s., expected 3"),
    (b"FIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nDATA ascii\n", "no 'z'"),
    (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 2 1\nWIDTH 1\nDATA ascii\n", "'y' has COUNT 2"),
    (b"FIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nWIDTH 1\nDATA ascii\n", "field 'z' has TYPE 'F' with SIZE 3"),
    (b"FIELDS x y z\nSIZE 4 4 2\nTYPE F F F\nWIDTH 1\nDATA ascii\n", "TYPE 'F' with SIZE 2 .F takes 4 or 8"),
    (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 2\nPOINTS 3\nDATA ascii\n", "POINTS 3 is not WIDTH"),
    (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH two\nDATA ascii\n", "WIDTH must be integers"),
    (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA lzma\n", "DATA 'lzma' is not one of"),
    (b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nDATA ascii\n", "no WIDTH line"),
    (b"FIELDS x y z\nFIELDS x y z\n", "FIELDS given twice"),
    (b"\xff\xfe binary junk\n", "not ASCII text"),
])
def test_malformed_headers_are_named(tmp_path, header, match):
    _bad(tmp_path, header + b"0 0 0\n", match)


def test_truncated_and_short_bodies_are_named(tmp_path):
    pts = np.arange(12, dtype="<f4").reshape(4, 3)
    _bad(tmp_path, _header(*XYZ3, 4, "binary") + pts.tobytes()[:-1], "PCD body holds 47 bytes, fewer than the 4 points")
    _bad(tmp_path, _header(*XYZ3, 4, "ascii") + b"0 0 0\n1 1 1\n", "fewer than the 4 points")
    _bad(tmp_path, _header(*XYZ3, 2, "ascii") + b"0 0 0\n1 1\n", r"point 1 \(line 13\) has 2 value.s., the header's "
                                                                 "fields take 3")
    _bad(tmp_path, _header(*XYZ3, 1, "ascii") + b"0 zero 0\n", "not a number")
    packed = _lzf_literals(pts.T.tobytes())
    whole = _header(*XYZ3, 4, "binary_compressed") + struct.pack("<II", len(packed), 48) + packed
    _bad(tmp_path, whole[:-5], "fewer than the .* its header declares")
    _bad(tmp_path, _header(*XYZ3, 4, "binary_compressed") + struct.pack("<II", len(packed), 40) + packed,
         "expands to 40 bytes; 4 points × 12 bytes are 48")
    _bad(tmp_path, _header(*XYZ3, 4, "binary_compressed") + b"\x01", "has no sizes")


def test_hostile_pcd_paths_are_refused_without_blocking(tmp_path):
    fifo = tmp_path / "pipe.pcd"
    os.mkfifo(fifo)
    with pytest.raises(PointCloudError, match="named pipe"):
        read_pcd(fifo)
    _bad(tmp_path, b"x" * (70 * 1024), "no PCD header")
    inf = tmp_path / "inf.pcd"
    inf.write_bytes(_header(*XYZ3, 1, "ascii") + b"inf 0 0\n")
    with pytest.raises(PointCloudError, match="infinite"):
        read_pcd(inf)


_LINES = [b"VERSION 0.7", b"FIELDS x y z", b"SIZE 4 4 4", b"TYPE F F F", b"COUNT 1 1 1", b"WIDTH 2", b"HEIGHT 1",
          b"POINTS 2", b"DATA ascii"]


@settings(max_examples=50, deadline=None)
@given(st.lists(st.sampled_from(_LINES + [b"FIELDS x z", b"SIZE 8 4 4", b"TYPE U F I", b"COUNT 1 3 1",
                                          b"WIDTH -1", b"POINTS 99999999999", b"DATA binary",
                                          b"DATA binary_compressed", b"# comment", b"", b"HEIGHT 0"]),
                max_size=12),
       st.binary(max_size=64))
def test_fuzzed_headers_parse_or_fail_cleanly(lines, body):
    raw = b"\n".join(lines) + b"\n" + body
    try:
        pts = parse_pcd(raw, "fuzz.pcd")
    except PointCloudError as exc:
        assert "fuzz.pcd" in str(exc)
    else:
        assert pts.ndim == 2 and pts.shape[1] == 3
