"""BVH files from the wild: every exporter's naming and layout, units, up axis, leniency, malformed files."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from artrack import BVHError, forward_kinematics, ground_truth_positions, read_bvh, tracking_skeleton, write_bvh
from artrack.errors import BVHWarning, SkeletonError
from artrack.io.bvh_units import guess_units

from .bvh_corpus import ADULT, CHILD, FAMILIES, expected_mapping, make_bvh, write


def _read(path, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = read_bvh(path, **kw)
    return m, [w for w in caught if issubclass(w.category, BVHWarning)]


def _segment(table, a, b, height):
    return height * abs(table[a][1][1] - table[b][1][1])


# ------------------------------------------------------------------ every exporter: units, up axis, mapping
CORPUS = [
    # (id, family, make_bvh keywords, expected unit, expected up axis)
    ("secondlife-inch", "secondlife", dict(unit="inch", height_m=1.8), "inch", "Y"),
    ("secondlife-avatar-cm", "secondlife_avatar", dict(unit="cm"), "cm", "Y"),
    ("reallusion-cm", "reallusion", dict(unit="cm", height_m=1.7), "cm", "Y"),
    ("asf-cmu-no-neck", "asf", dict(unit="cmu", height_m=1.65), "cmu", "Y"),
    ("mixamo-cm", "mixamo", dict(unit="cm"), "cm", "Y"),
    ("no-neck-m", "noneck", dict(unit="m", height_m=1.6), "m", "Y"),
    ("biped-z-up-cm", "biped", dict(unit="cm", up="Z"), "cm", "Z"),
    ("mixamo-z-up-m", "mixamo", dict(unit="m", up="Z"), "m", "Z"),
    ("xsens-mm", "xsens", dict(unit="mm", height_m=1.85), "mm", "Y"),
    ("rokoko-cm", "rokoko", dict(unit="cm"), "cm", "Y"),
    ("motive-m", "motive", dict(unit="m", height_m=1.7), "m", "Y"),
    ("mocapnet-cm", "mocapnet", dict(unit="cm"), "cm", "Y"),
    ("unreal-cm", "unreal", dict(unit="cm"), "cm", "Y"),
    ("mocapbank-cm", "mocapbank", dict(unit="cm", height_m=1.63), "cm", "Y"),
    ("child-inch", "mixamo", dict(body="child", height_m=1.0, unit="inch"), "inch", "Y"),
    ("child-cm", "mixamo", dict(body="child", height_m=1.05, unit="cm"), "cm", "Y"),
    ("child-cmu", "asf", dict(body="child", height_m=1.1, unit="cmu"), "cmu", "Y"),
    ("tall-inch", "secondlife", dict(unit="inch", height_m=1.95), "inch", "Y"),
]


@pytest.mark.parametrize("family, kw, unit, up", [c[1:] for c in CORPUS], ids=[c[0] for c in CORPUS])
def test_corpus_units_up_axis_and_tracking_model(tmp_path, family, kw, unit, up):
    m, warned = _read(write(tmp_path, make_bvh(family, **kw)))
    assert m.units == unit and m.up_axis == up
    assert m.units_confidence >= 0.6 and not warned
    model = tracking_skeleton(m)
    # the model's segments are the body's, in metres: the unit was right and the joints the right ones
    table = CHILD if kw.get("body") == "child" else ADULT
    height = kw.get("height_m", 1.75)
    rest = forward_kinematics(model, model.zero_pose())
    for a, b in (("l_hip", "l_knee"), ("l_knee", "l_ankle"), ("l_shoulder", "l_elbow"), ("l_elbow", "l_wrist")):
        got = np.linalg.norm(rest[model.index(a)] - rest[model.index(b)])
        assert got == pytest.approx(_segment(table, a, b, height), rel=0.02)
    # the mapping is the expected one; a missing neck is synthesised on the bone into the head
    names = dict(zip(model.joint_names, model.ground_truth))
    for point, joint in expected_mapping(family).items():
        if joint is None:
            assert point == "neck" and names["neck"].startswith("lerp(")
        else:
            assert names[point] == joint, point
    # whatever the file's up axis, the model and its ground truth stand along +Y, the left at +X
    gt = ground_truth_positions(m, model)
    up_vec = gt[:, model.index("head")] - gt[:, model.index("pelvis")]
    assert np.all(up_vec[:, 1] > 0.8 * np.linalg.norm(up_vec, axis=1))
    assert rest[model.index("head"), 1] > rest[model.index("pelvis"), 1] > rest[model.index("l_ankle"), 1]


def test_synthesised_neck_sits_level_with_the_shoulders(tmp_path):
    m, _ = _read(write(tmp_path, make_bvh("noneck", frames=1)))
    model = tracking_skeleton(m)
    gt = ground_truth_positions(m, model)[0]
    neck_y = gt[model.index("neck"), 1]
    shoulders_y = 0.5 * (gt[model.index("l_shoulder"), 1] + gt[model.index("r_shoulder"), 1])
    assert neck_y == pytest.approx(shoulders_y, abs=0.02)


@pytest.mark.parametrize("parts, unit, body_part", [("legs", "cm", "l_knee"), ("legs", "inch", "l_knee"),
                                                   ("hand", "cm", None), ("hand", "inch", None),
                                                   ("legs", "m", "l_knee")])
def test_partial_skeletons_units_from_the_segments(tmp_path, parts, unit, body_part):
    m, warned = _read(write(tmp_path, make_bvh("mixamo", parts=parts, unit=unit)))
    assert m.units == unit and m.units_confidence >= 0.6 and not warned
    # a partial body cannot give the tracking model; the error lists what is missing
    with pytest.raises(SkeletonError) as info:
        tracking_skeleton(m)
    text = str(info.value)
    assert "no joint matched" in text and "Model points" in text and "The file's joints" in text
    assert "'head'" in text


def test_a_skeleton_with_no_human_segment_cannot_tell_its_unit(tmp_path):
    text = make_bvh("mixamo").replace("mixamorig:", "bone_")
    text = re.sub(r"(Left|Right)(UpLeg|Leg|Foot|Arm|ForeArm|Hand|Shoulder)", r"x\2\1", text)
    text = text.replace("bone_Hips", "base").replace("bone_Neck", "n1").replace("bone_Head", "top")
    m, warned = _read(write(tmp_path, text))
    assert m.units_confidence <= 0.5
    assert warned and "cannot tell the length unit" in str(warned[0].message) and "scale=" in str(warned[0].message)
    m2, warned2 = _read(write(tmp_path, text, "b.bvh"), scale="cm")
    assert m2.units == "cm" and m2.units_confidence == 1.0 and not warned2


def test_guess_units_reports_the_body():
    names = ["Hips", "LeftUpLeg", "LeftLeg", "LeftFoot"]
    parents = [-1, 0, 1, 2]
    pos = np.array([[0, 96.0, 0], [9, 93, 0], [9, 50, 0], [9, 7, 0]])  # an adult's leg in cm
    g = guess_units(names, parents, pos)
    assert g.unit == "cm" and g.body == "adult" and g.basis == ("thigh", "shank")
    assert g.height_m == pytest.approx(0.43 / 0.2455, rel=0.05)
    assert sum(g.posterior.values()) == pytest.approx(1.0)


# ------------------------------------------------------------------ layouts
LAYOUTS = {
    "crlf": dict(newline="\r\n"),
    "cr-only": dict(newline="\r"),
    "spaces": dict(indent="  "),
    "scientific": dict(sci=True),
    "positions-everywhere": dict(positions_everywhere=True),
    "rotation-order-xyz": dict(rotation_order="XYZ"),
}


@pytest.mark.parametrize("layout", list(LAYOUTS), ids=list(LAYOUTS))
def test_layouts_read_the_same_body(tmp_path, layout):
    base, _ = _read(write(tmp_path, make_bvh("rokoko", seed=3), "base.bvh"))
    m, warned = _read(write(tmp_path, make_bvh("rokoko", seed=3, **LAYOUTS[layout])))
    assert not warned and m.units == "cm" and m.n_frames == 3
    if layout in ("positions-everywhere", "rotation-order-xyz"):
        # other channels, the same skeleton: the same limbs (the rigid segments: arms and legs)
        a, b = tracking_skeleton(base), tracking_skeleton(m)
        limbs = [i for i, (p, c) in enumerate(a.bones) if a.joint_names[c][2:] in ("elbow", "wrist", "knee", "ankle")]
        assert len(limbs) == 8
        np.testing.assert_allclose(a.bone_lengths[limbs], b.bone_lengths[limbs], rtol=1e-9)
    else:
        np.testing.assert_allclose(m.positions(), base.positions(), atol=1e-7)


def test_one_frame_file(tmp_path):
    m, _ = _read(write(tmp_path, make_bvh("unreal", frames=1)))
    assert m.n_frames == 1 and m.units == "cm"
    assert tracking_skeleton(m).n_joints == 16


def test_joint_names_with_spaces(tmp_path):
    m, _ = _read(write(tmp_path, make_bvh("biped")))
    assert "Bip01 L Thigh" in m.joint_names and "Bip01 Head_end" in m.joint_names


# ------------------------------------------------------------------ lenient where other readers are
def test_extra_frame_lines_warn_and_keep_the_declared_frames(tmp_path):
    text = make_bvh("mixamo", frames=3, extra_frames=1)
    p = write(tmp_path, text)
    m, warned = _read(p)
    assert m.n_frames == 3
    line = text.splitlines().index(text.splitlines()[-1]) + 1
    assert len(warned) == 1
    msg = str(warned[0].message)
    assert msg.startswith(f"{p}:{line}:") and "more frame lines than the 3 declared" in msg
    with pytest.raises(BVHError) as info:
        read_bvh(p, strict=True)
    assert info.value.line == line and "strict" in str(info.value)


def test_trailing_short_records_warn(tmp_path):
    # a family of Second Life files ends with records like "3 1 9 99" after the frames
    text = make_bvh("secondlife", unit="inch", frames=2, trailing=("3 1 9 99", "0 0"))
    p = write(tmp_path, text)
    m, warned = _read(p)
    assert m.n_frames == 2 and len(warned) == 1
    first = text.splitlines().index("3 1 9 99") + 1
    assert f"{p}:{first}:" in str(warned[0].message) and "2 line(s)" in str(warned[0].message)
    with pytest.raises(BVHError, match="strict"):
        read_bvh(p, strict=True)


def test_fewer_frame_lines_than_declared_stays_an_error(tmp_path):
    text = make_bvh("mixamo", frames=3).replace("Frames: 3", "Frames: 5")
    with pytest.raises(BVHError, match="declares 5 frames but the file has 3"):
        read_bvh(write(tmp_path, text))


# ------------------------------------------------------------------ strict where it matters
SMALL = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 10 0
    }
  }
}
MOTION
Frames: 1
Frame Time: 0.04
0 90 0 0 0 0 0 0 0
"""


def _line_of(text, fragment, occurrence=0):
    hits = [i + 1 for i, l in enumerate(text.splitlines()) if fragment in l]
    return hits[occurrence]


MALFORMED = [
    ("end-last-before-motion",
     lambda t: t.replace("    End Site\n    {\n      OFFSET 0 10 0\n    }\n  }\n}\n", "    End\n"),
     "the HIERARCHY ends before 'Site' after 'End'", lambda t: _line_of(t, "End")),
    ("end-without-site", lambda t: t.replace("End Site", "End"), "'End' without 'Site' (got '{')",
     lambda t: _line_of(t, "{", 2)),
    ("joint-without-channels", lambda t: t.replace("    CHANNELS 3 Zrotation Xrotation Yrotation\n", ""),
     "joint 'Spine' has no CHANNELS line", lambda t: _line_of(t, "JOINT Spine")),
    ("duplicate-names", lambda t: t.replace("JOINT Spine", "JOINT Hips"),
     "duplicate joint name 'Hips' (first defined on line 2)", lambda t: _line_of(t, "JOINT Hips")),
    ("root-without-children",
     lambda t: t.replace(t[t.index("  JOINT Spine"):t.index("}\nMOTION")], "").replace(
         "6 Xposition Yposition Zposition Zrotation Xrotation Yrotation", "3 Xposition Yposition Zposition").replace(
         "0 90 0 0 0 0 0 0 0", "0 90 0"),
     "the root 'Hips' has no children", lambda t: _line_of(t, "ROOT Hips")),
    ("absurd-offset", lambda t: t.replace("OFFSET 0 10 0\n    CHANNELS", "OFFSET 0 1e308 0\n    CHANNELS"),
     "the bone into 'Spine' is", lambda t: _line_of(t, "1e308")),
    ("bone-over-100-m", lambda t: t.replace("OFFSET 0 10 0\n    CHANNELS", "OFFSET 0 1e5 0\n    CHANNELS"),
     "m long in", lambda t: _line_of(t, "1e5")),
    ("absurd-position", lambda t: t.replace("0 90 0 0 0 0 0 0 0", "0 1e300 0 0 0 0 0 0 0"),
     "frame 0: a position beyond", lambda t: _line_of(t, "1e300")),
    ("nan-value", lambda t: t.replace("0 90 0 0 0 0 0 0 0", "0 nan 0 0 0 0 0 0 0"),
     "frame 0: non-finite value", lambda t: _line_of(t, "nan")),
    ("unclosed-brace", lambda t: t.split("MOTION")[0].rstrip("}\n") + "\nMOTION\n",
     "the HIERARCHY ends before the '}' closing 'Spine'", lambda t: _line_of(t, "MOTION") - 2),
    ("no-motion", lambda t: t.split("MOTION")[0], "no MOTION section", lambda t: len(t.splitlines())),
    ("joint-without-name", lambda t: t.replace("JOINT Spine", "JOINT\nSpine"), "JOINT without a name",
     lambda t: _line_of(t, "JOINT")),
    ("two-roots", lambda t: t.replace("MOTION", "ROOT Other\n{\n OFFSET 0 0 0\n}\nMOTION"),
     "unexpected 'ROOT' after the root joint", lambda t: _line_of(t, "ROOT Other")),
    ("channels-in-end-site", lambda t: t.replace("      OFFSET 0 10 0\n    }", "      OFFSET 0 10 0\n CHANNELS 0\n    }"),
     "an End Site cannot have CHANNELS", lambda t: _line_of(t, "CHANNELS 0")),
    ("second-offset", lambda t: t.replace("    OFFSET 0 10 0\n    CHANNELS", "    OFFSET 0 10 0\nOFFSET 1 2 3\n    CHANNELS"),
     "joint 'Spine' has a second OFFSET", lambda t: _line_of(t, "OFFSET 1 2 3")),
    ("short-frame", lambda t: t.replace("0 90 0 0 0 0 0 0 0", "0 90 0 0 0 0 0 0"),
     "frame 0 has 8 values, expected 9", lambda t: _line_of(t, "0 90 0")),
]


@pytest.mark.parametrize("case, message, line", [c[1:] for c in MALFORMED], ids=[c[0] for c in MALFORMED])
def test_malformed_files_exact_error_and_line(tmp_path, case, message, line):
    text = case(SMALL)
    assert text != SMALL
    p = write(tmp_path, text)
    with pytest.raises(BVHError) as info:
        read_bvh(p, scale=0.01)
    assert message in str(info.value)
    expected = line(text)
    assert str(info.value).startswith(f"{p}:{expected}:")
    assert info.value.line == expected


def test_small_file_itself_reads(tmp_path):
    m = read_bvh(write(tmp_path, SMALL), scale=0.01)
    assert m.joint_names == ("Hips", "Spine", "Spine_end")


def test_several_end_sites_on_one_joint_get_distinct_names(tmp_path):
    text = SMALL.replace("    End Site", "    End Site\n    {\n      OFFSET 1 0 0\n    }\n    End Site")
    m = read_bvh(write(tmp_path, text), scale=0.01)
    assert m.joint_names == ("Hips", "Spine", "Spine_end", "Spine_end2")


def test_a_5000_deep_chain_parses_without_recursion(tmp_path):
    depth = 5000
    lines = ["HIERARCHY", "ROOT j0", "{", "OFFSET 0 0 0", "CHANNELS 3 Xposition Yposition Zposition"]
    for k in range(1, depth):
        lines += [f"JOINT j{k}", "{", "OFFSET 0 0.01 0", "CHANNELS 1 Zrotation"]
    lines += ["End Site", "{", "OFFSET 0 0.01 0", "}"] + ["}"] * depth
    lines += ["MOTION", "Frames: 2", "Frame Time: 0.1", " ".join(["0"] * (3 + depth - 1)),
              " ".join(["1"] * (3 + depth - 1))]
    m, _ = _read(write(tmp_path, "\n".join(lines) + "\n"), scale=1.0)
    assert m.skeleton.n_joints == depth + 1 and m.n_frames == 2
    assert m.skeleton.parents[-1] == depth - 1


# ------------------------------------------------------------------ written files open in other tools
def _bvhio_positions(path, scale, n_frames):
    bvhio = pytest.importorskip("bvhio")
    root = bvhio.readAsHierarchy(str(path))
    layout = root.layout()
    out = {}
    for f in range(n_frames):
        root.loadPose(f)
        out[f] = {joint.Name: np.array(joint.PositionWorld, dtype=float) * scale for joint, _, _ in layout}
    return out


@pytest.mark.parametrize("family, kw", [("mixamo", {}), ("biped", dict(up="Z")),
                                        ("rokoko", dict(positions_everywhere=True))])
def test_written_files_open_in_bvhio_with_the_same_positions(tmp_path, family, kw):
    m, _ = _read(write(tmp_path, make_bvh(family, frames=4, **kw)))
    out = tmp_path / "written.bvh"
    write_bvh(out, m)
    back, warned = _read(out)
    assert not warned and back.joint_names == m.joint_names and back.units == m.units
    assert back.up_axis == m.up_axis
    np.testing.assert_allclose(back.positions(), m.positions(), atol=1e-7)
    theirs = _bvhio_positions(out, m.scale, m.n_frames)
    pos = m.positions()
    for f, joints in theirs.items():
        for name, p in joints.items():
            # bvhio names End Sites after their parent too; it computes in float32
            j = m.skeleton.index(name) if name in m.joint_names else None
            if j is not None:
                np.testing.assert_allclose(pos[f, j], p, atol=1e-5 + 1e-6 * np.abs(p).max())


def test_written_tracking_estimate_opens_in_bvhio(tmp_path):
    from artrack import default_motion

    m = default_motion(n_frames=5)
    out = tmp_path / "estimate.bvh"
    write_bvh(out, m)
    theirs = _bvhio_positions(out, 1.0, 5)
    pos = m.positions()
    for f, joints in theirs.items():
        for name, p in joints.items():
            if name in m.joint_names:
                np.testing.assert_allclose(pos[f, m.skeleton.index(name)], p, atol=1e-5)
    assert set(m.joint_names) <= set(theirs[0]) | {n for n in m.joint_names if not m.skeleton.children[
        m.skeleton.index(n)]}


def test_motion_defaults_keep_old_constructors():
    from artrack import Motion, default_human

    sk = default_human()
    m = Motion(sk, np.zeros((2, sk.n_dof)), 0.1)
    assert m.up_axis == "Y" and m.units_confidence == 1.0 and m.joint_map is None
    np.testing.assert_array_equal(m.upright_positions(), m.positions())
    z = Motion(sk, np.zeros((2, sk.n_dof)), 0.1, up_axis="Z")
    np.testing.assert_allclose(z.upright_positions() @ z.up_rotation, z.positions(), atol=1e-12)
    assert z.slice(0, 1).up_axis == "Z"
    with pytest.raises(ValueError, match="up_axis"):
        Motion(sk, np.zeros((2, sk.n_dof)), 0.1, up_axis="W")


def test_all_families_are_in_the_corpus():
    assert {c[1] for c in CORPUS} == set(FAMILIES)


def test_round_trip_is_exact_names_channels_and_text(tmp_path):
    from artrack import default_motion

    for k, m in enumerate([read_bvh(write(tmp_path, make_bvh("biped", frames=3), "a.bvh")), default_motion(4)]):
        first, second = tmp_path / f"first{k}.bvh", tmp_path / f"second{k}.bvh"
        write_bvh(first, m)
        back = read_bvh(first, scale=m.scale)
        assert back.joint_names == m.joint_names  # the tracking model's leaves keep their names
        for field in ("dof_joint", "dof_kind", "dof_axis", "parents"):
            np.testing.assert_array_equal(getattr(back.skeleton, field), getattr(m.skeleton, field))
        np.testing.assert_allclose(back.positions(), m.positions(), atol=1e-7)
        write_bvh(second, back)
        assert second.read_text() == first.read_text()  # writing what was read changes nothing


def test_writing_a_deep_chain_does_not_recurse(tmp_path):
    depth = 3000
    lines = ["HIERARCHY", "ROOT j0", "{", "OFFSET 0 0 0", "CHANNELS 3 Xposition Yposition Zposition"]
    for k in range(1, depth):
        lines += [f"JOINT j{k}", "{", "OFFSET 0 0.01 0", "CHANNELS 1 Zrotation"]
    lines += ["End Site", "{", "OFFSET 0 0.01 0", "}"] + ["}"] * depth
    lines += ["MOTION", "Frames: 1", "Frame Time: 0.1", " ".join(["0.5"] * (3 + depth - 1))]
    m, _ = _read(write(tmp_path, "\n".join(lines) + "\n"), scale=1.0)
    out = tmp_path / "deep_out.bvh"
    write_bvh(out, m)
    back, _ = _read(out, scale=1.0)
    assert back.joint_names == m.joint_names
    np.testing.assert_array_equal(back.theta, m.theta)


def test_an_end_site_never_takes_a_real_joints_name(tmp_path):
    text = SMALL.replace("    End Site\n    {\n      OFFSET 0 10 0\n    }\n",
                         "    End Site\n    {\n      OFFSET 0 10 0\n    }\n    JOINT Spine_end\n    {\n"
                         "      OFFSET 1 0 0\n      CHANNELS 0\n    }\n")
    m = read_bvh(write(tmp_path, text), scale=0.01)
    assert m.joint_names == ("Hips", "Spine", "Spine_end_", "Spine_end")
    out = tmp_path / "names.bvh"
    write_bvh(out, m)
    assert read_bvh(out, scale=0.01).joint_names == m.joint_names
