"""``artrack inspect`` and the --joint-map / --scale-units options of the commands that read a BVH."""

from __future__ import annotations

import json

import numpy as np
from typer.testing import CliRunner

from artrack.cli import app

from ..io.bvh_corpus import make_bvh, write

runner = CliRunner()


def test_inspect_text_shows_tree_units_up_axis_and_mapping(tmp_path):
    p = write(tmp_path, make_bvh("asf", unit="cmu", up="Z", frames=4))
    r = runner.invoke(app, ["inspect", str(p)])
    assert r.exit_code == 0, r.output
    out = r.output
    assert "4 frames at 30 Hz" in out
    assert "units: cmu" in out and "confidence" in out and "adult" in out
    assert "up axis: Z (from feet to head); turned to Y up for the tracker" in out
    assert "root [Xp Yp Zp Zr Xr Yr]" in out and "lfemur [Zr Xr Yr]" in out and "head_end (End Site)" in out
    assert "l_shoulder  <- lhumerus (alias)" in out
    assert "neck        <- synthesised on thorax -> head (lerp(thorax,head," in out
    assert out.rstrip().endswith("built")


def test_inspect_json(tmp_path):
    p = write(tmp_path, make_bvh("secondlife", unit="inch", frames=2, trailing=("3 1 9 99",)))
    r = runner.invoke(app, ["inspect", str(p), "--json"])
    assert r.exit_code == 0, r.output
    rep = json.loads(r.output)
    assert rep["frames"] == 2 and rep["frame_rate_hz"] > 29
    assert rep["units"]["unit"] == "inch" and rep["units"]["confidence"] > 0.6 and not rep["units"]["given"]
    assert rep["up_axis"]["axis"] == "Y"
    assert rep["mapping"]["l_shoulder"] == {"joint": "lShldr", "how": "alias"}
    assert rep["mapping"]["r_knee"]["joint"] == "rShin"
    assert rep["tracking_model"]["built"] is True
    assert len(rep["warnings"]) == 1 and "more frame lines" in rep["warnings"][0]
    assert rep["tree"][0] == {"name": "hip", "parent": None, "depth": 0, "end_site": False, "length_m": 0.0,
                              "channels": ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation",
                                           "Yrotation"]}
    r = runner.invoke(app, ["inspect", str(p), "--strict"])
    assert r.exit_code == 2 and "strict" in r.output


def _odd_names(text: str) -> str:
    # a rig whose arms no alias knows
    for side in ("Left", "Right"):
        text = (text.replace(f"mixamorig:{side}ForeArm", f"{side[0]}_bone_B").replace(f"mixamorig:{side}Arm",
                f"{side[0]}_bone_A").replace(f"mixamorig:{side}Hand", f"{side[0]}_bone_C"))
    return text


def test_inspect_partial_mapping_and_a_joint_map_file(tmp_path):
    p = write(tmp_path, _odd_names(make_bvh("mixamo", frames=2)))
    r = runner.invoke(app, ["inspect", str(p), "--json"])
    rep = json.loads(r.output)
    assert rep["tracking_model"]["built"] is False
    assert set(rep["tracking_model"]["missing"]) == {"l_elbow", "l_wrist", "r_elbow", "r_wrist"}
    # without an upper arm, the clavicle ("LeftShoulder") is the best the aliases can do: the map corrects it
    assert rep["mapping"]["l_shoulder"] == {"joint": "mixamorig:LeftShoulder", "how": "alias"}
    assert "L_bone_A" in rep["tracking_model"]["error"] and "Model points" in rep["tracking_model"]["error"]
    jm = tmp_path / "map.toml"
    jm.write_text("\n".join(f'{s.lower()}_{p} = "{s}_bone_{k}"' for s in "LR"
                            for p, k in (("shoulder", "A"), ("elbow", "B"), ("wrist", "C"))) + "\n")
    r = runner.invoke(app, ["inspect", str(p), "--json", "--joint-map", str(jm)])
    rep = json.loads(r.output)
    assert rep["tracking_model"]["built"] is True
    assert rep["mapping"]["l_elbow"] == {"joint": "L_bone_B", "how": "user"}
    assert rep["mapping"]["l_shoulder"] == {"joint": "L_bone_A", "how": "user"}
    # the same file drives a command that builds the tracking model
    out = tmp_path / "pts.npz"
    r = runner.invoke(app, ["simulate", str(p), "--frames", "1", "--sim-points", "50", "--joint-map", str(jm),
                            "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert np.load(out, allow_pickle=False)["truth"].shape[:2] == (1, 16)
    r = runner.invoke(app, ["simulate", str(p), "--frames", "1", "--sim-points", "50", "--out", str(out)])
    assert r.exit_code == 2 and "cannot map skeleton" in r.output and "--joint-map" in r.output


def test_joint_map_file_errors(tmp_path):
    p = write(tmp_path, make_bvh("mixamo", frames=1))
    bad = tmp_path / "bad.toml"
    bad.write_text('elbow_left = "X"\n')
    r = runner.invoke(app, ["inspect", str(p), "--joint-map", str(bad)])
    assert r.exit_code == 2 and "bad.toml" in r.output and "'elbow_left' is not a point" in r.output
    bad.write_text('l_elbow = "NoSuchJoint"\n')
    r = runner.invoke(app, ["inspect", str(p), "--joint-map", str(bad)])
    assert r.exit_code == 2 and "no joint 'NoSuchJoint'" in r.output
    bad.write_text("l_elbow = [\n")
    r = runner.invoke(app, ["inspect", str(p), "--joint-map", str(bad)])
    assert r.exit_code == 2 and "not a TOML file" in r.output


def test_scale_units_option(tmp_path):
    p = write(tmp_path, make_bvh("mixamo", frames=1, unit="cm"))
    r = runner.invoke(app, ["inspect", str(p), "--json", "--scale-units", "inch"])
    rep = json.loads(r.output)
    assert rep["units"]["unit"] == "inch" and rep["units"]["given"] and rep["units"]["confidence"] == 1.0
    assert rep["units"]["detected"] == "cm"
    r = runner.invoke(app, ["inspect", str(p), "--json", "--scale-units", "0.01"])
    assert json.loads(r.output)["units"]["unit"] == "cm"
    r = runner.invoke(app, ["inspect", str(p), "--scale-units", "furlong"])
    assert r.exit_code == 2 and "scale must be one of" in r.output


def test_inspect_malformed_file_is_a_clean_error(tmp_path):
    p = write(tmp_path, make_bvh("mixamo", frames=1).replace("End Site", "End"))
    r = runner.invoke(app, ["inspect", str(p)])
    assert r.exit_code == 2 and "'End' without 'Site'" in r.output and "Traceback" not in r.output


def test_commands_print_bvh_warnings_as_lines(tmp_path):
    p = write(tmp_path, make_bvh("secondlife", unit="inch", frames=2, trailing=("3 1 9 99",)))
    out = tmp_path / "pts.npz"
    r = runner.invoke(app, ["simulate", str(p), "--frames", "1", "--sim-points", "30", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert f"warning: {p}:" in r.output and "more frame lines than the 2 declared" in r.output
    assert "BVHWarning" not in r.output
