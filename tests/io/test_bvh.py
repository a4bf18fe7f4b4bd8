"""BVH reading and writing: real clips, round trips, malformed files."""

from __future__ import annotations

import re

import numpy as np
import pytest

from artrack import BVHError, read_bvh, write_bvh
from artrack.io.bvh import UNITS, detect_scale

from ..conftest import ALL_CLIPS, BANDAI, CMU, needs_data

MINIMAL = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Chest
\t{
\t\tOFFSET 0 50 0
\t\tCHANNELS 3 Xrotation Yrotation Zrotation
\t\tJOINT Head
\t\t{
\t\t\tOFFSET 0 30 0
\t\t\tCHANNELS 3 Yrotation Zrotation Xrotation
\t\t\tEnd Site
\t\t\t{
\t\t\t\tOFFSET 0 20 0
\t\t\t}
\t\t}
\t}
\tJOINT Leg
\t{
\t\tOFFSET 10 0 0
\t\tCHANNELS 4 Yposition Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -90 0
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.04
0 100 0 0 0 0 0 0 0 0 0 0 5 0 0 0
1 100 2 90 0 0 10 0 0 0 0 0 5 0 0 0
"""


def write(tmp_path, text, name="clip.bvh", newline="\n"):
    p = tmp_path / name
    p.write_bytes(text.replace("\n", newline).encode())
    return p


def test_minimal_file_parsed_exactly(tmp_path):
    m = read_bvh(write(tmp_path, MINIMAL), scale=0.01)
    assert m.joint_names == ("Hips", "Chest", "Head", "Head_end", "Leg", "Leg_end")
    assert m.theta.shape == (2, 16)
    assert m.frame_time == pytest.approx(0.04)
    assert m.units == "cm"
    p = m.positions()
    # frame 0: root at (0, 1, 0); chest 0.5 above; head end 1.0 above the root
    np.testing.assert_allclose(p[0, 0], [0, 1.0, 0], atol=1e-12)
    np.testing.assert_allclose(p[0, 3], [0, 2.0, 0], atol=1e-12)
    # the Leg's Yposition channel replaces its OFFSET's y (0) by 5 cm: (0.1, 0.05, 0) from the root
    np.testing.assert_allclose(p[0, 4], [0.1, 1.05, 0], atol=1e-12)
    # frame 1: root turned 90° about z: the chest (0, .5, 0) goes to (-.5, 0, 0)
    np.testing.assert_allclose(p[1, 1], [0.01 - 0.5, 1.0, 0.02], atol=1e-12)


def test_crlf_and_tabs_and_detected_units(tmp_path):
    a = read_bvh(write(tmp_path, MINIMAL, "lf.bvh"))
    b = read_bvh(write(tmp_path, MINIMAL.replace("\t", "  "), "crlf.bvh", newline="\r\n"))
    assert a.units == b.units == "cm"  # 2 m tall skeleton in cm
    np.testing.assert_array_equal(a.positions(), b.positions())


@pytest.mark.parametrize("case, message", [
    (lambda t: t.split("MOTION")[0][:200], "truncated"),
    (lambda t: t.replace("0 100 0 0 0 0 0 0 0 0 0 0 5 0 0 0", "0 100 0 0 0 0 0 0 0 0 0 0 5 0 0"), "has 15 values, expected 16"),
    (lambda t: t.replace("1 100 2 90", "1 100 abc 90"), "non-numeric value 'abc'"),
    (lambda t: t.replace("Yrotation Zrotation Xrotation", "Yrotation Wrotation Xrotation"), "unknown channel name 'Wrotation'"),
    (lambda t: t.replace("Frames: 2", "Frames: 3"), "declares 3 frames but the file has 2"),
    (lambda t: t.replace("Frames: 2", "Frames: 1"), "more frame lines than the 1"),
    (lambda t: t.replace("OFFSET 0 30 0", "OFFSET 0 x 0"), "OFFSET: expected a number"),
    (lambda t: t.replace("Frame Time: 0.04", "Frame Time: -1"), "Frame Time must be positive"),
])
def test_malformed_files_name_file_and_line(tmp_path, case, message):
    p = write(tmp_path, case(MINIMAL), "bad.bvh")
    with pytest.raises(BVHError) as info:
        read_bvh(p, strict=True)  # strict: extra frame lines are errors too
    text = str(info.value)
    assert message in text
    assert str(p) in text
    assert info.value.line is not None and info.value.line >= 1


def test_error_line_numbers_are_exact(tmp_path):
    p = write(tmp_path, MINIMAL.replace("1 100 2 90", "1 100 abc 90"))
    with pytest.raises(BVHError) as info:
        read_bvh(p)
    assert info.value.line == MINIMAL.splitlines().index("1 100 2 90 0 0 10 0 0 0 0 0 5 0 0 0") + 1


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(BVHError, match="cannot read file"):
        read_bvh(tmp_path / "nope.bvh")


def test_bad_scale_rejected(tmp_path):
    with pytest.raises(ValueError, match="scale must be a positive"):
        read_bvh(write(tmp_path, MINIMAL), scale=-1)


def test_detect_scale_candidates():
    parents = np.array([-1, 0])
    for unit, factor in UNITS.items():
        height_m = 1.55
        pos = np.array([[0, 0, 0], [0, height_m / factor, 0]])
        scale, name, _ = detect_scale(None, parents, pos)
        assert name == unit and scale == factor


def test_round_trip_minimal(tmp_path):
    m = read_bvh(write(tmp_path, MINIMAL))
    out = tmp_path / "out.bvh"
    write_bvh(out, m)
    m2 = read_bvh(out)
    np.testing.assert_allclose(m2.positions(), m.positions(), atol=1e-6)
    assert m2.frame_time == pytest.approx(m.frame_time)


@needs_data
@pytest.mark.parametrize("path", ALL_CLIPS, ids=lambda p: p.name)
def test_every_shared_clip_reads(path):
    m = read_bvh(path)
    declared = int(re.search(r"Frames:\s*(\d+)", path.read_text()).group(1))
    assert m.n_frames == declared
    assert np.all(np.isfinite(m.theta))
    expected = "cm" if path in BANDAI else "cmu"
    assert m.units == expected
    height = np.ptp(m.positions()[0], axis=0)[1]  # both datasets are Y-up; the root may stand far off
    assert 1.2 < height < 2.0


@needs_data
@pytest.mark.parametrize("path", ALL_CLIPS, ids=lambda p: p.name)
def test_forward_kinematics_equals_bvhio(path):
    bvhio = pytest.importorskip("bvhio")
    m = read_bvh(path)
    pos = m.positions()
    root = bvhio.readAsHierarchy(str(path))
    layout = root.layout()
    frames = np.unique(np.linspace(0, m.n_frames - 1, 12).astype(int))
    for f in frames:
        root.loadPose(int(f))
        for joint, _, _ in layout:
            theirs = np.array(joint.PositionWorld) * m.scale
            # bvhio computes in float32: its rounding grows with the distance from the origin
            # (about 1e-6 m for a walker 4 m away), ours is float64
            tol = 1e-6 + 4e-7 * np.abs(theirs).max()
            np.testing.assert_allclose(pos[f, m.skeleton.index(joint.Name)], theirs, atol=tol)


@needs_data
@pytest.mark.parametrize("path", BANDAI[:1] + CMU[:1], ids=lambda p: p.name)
def test_round_trip_shared_clips(tmp_path, path):
    m = read_bvh(path)
    out = tmp_path / "rt.bvh"
    write_bvh(out, m)
    m2 = read_bvh(out)
    assert m2.units == m.units
    np.testing.assert_allclose(m2.positions(), m.positions(), atol=1e-6)
    # and in metres
    write_bvh(out, m, units="m")
    np.testing.assert_allclose(read_bvh(out).positions(), m.positions(), atol=1e-6)
