"""``artrack learn`` and ``artrack track --library``/the bundled library, end to end on shared clips."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from artrack.cli import app
from artrack.tracking.clip import prepare_clip
from artrack.priors.library.pooled import load_library

runner = CliRunner()


def test_learn_then_track_with_the_library(data_dir, tmp_path):
    clips = [str(data_dir / "bandai" / f) for f in ("bye_normal_001.bvh", "raise-up-both-hands_normal_001.bvh")]
    lib_path = tmp_path / "priors.json"
    r = runner.invoke(app, ["learn", *clips, "--out", str(lib_path), "--no-calibrate", "--quiet",
                            "--attribution", "Bandai Namco Research Motion Dataset, CC BY-NC 4.0"])
    assert r.exit_code == 0, r.output
    lib = load_library(lib_path)
    assert [c["name"] for c in lib.provenance["clips"]] == ["bye_normal_001", "raise-up-both-hands_normal_001"]
    assert lib.provenance["attribution"] == ["Bandai Namco Research Motion Dataset, CC BY-NC 4.0"]
    for extra, source in ((["--library", str(lib_path)], f"library:{lib_path} (2 clips)"),
                          ([], "regimes:artrack-"),
                          (["--limb-spread", "pooled"], "library:artrack-"),
                          (["--learn-from-clip"], "clip:")):
        out = tmp_path / ("run" + "".join(extra).replace("/", "_")[-20:])
        r = runner.invoke(app, ["track", clips[1], "-n", "12", "-t", "4", "--prior", "angular", "-q",
                                "-o", str(out), *extra])
        assert r.exit_code == 0, r.output
        m = json.loads((out / "metrics.json").read_text())
        assert m["prior_source"].startswith(source)
        # the default regimes: a person raising both hands in place gets the in-place random walk
        assert m["dynamics"] == ("constant-velocity" if extra[:1] in (["--library"], ["--limb-spread"])
                                 else "random-walk")
        assert ("regime" in m) == (extra == [])
        assert m["camera_placement"]["mode"] == "front" and m["out_of_view_frames"] == []
        if not extra:  # the bundled two regimes: a person raising both hands stands
            assert m["regime"]["regime"] == "standing" and m["prior_source"].endswith(": standing")
        # the library's trunk prior is in the weights (the user's own library learned one too); the
        # paper's protocol has none
        if extra[:1] == ["--learn-from-clip"]:
            assert m["trunk_prior"] is None
        else:
            assert m["trunk_prior"]["dofs"] == ["spine.Rx", "spine.Rz", "spine.Ry",  # + the hips' abduction, twist
                                                "l_hip.Rz", "l_hip.Ry", "r_hip.Rz", "r_hip.Ry"]
            assert all(s >= 0.05 for s in m["trunk_prior"]["std_rad"])
        if extra[:1] == ["--library"]:
            np.testing.assert_allclose(m["trunk_prior"]["mean_rad"], np.round(lib.trunk_prior.mean, 4))
    off = tmp_path / "off"
    r = runner.invoke(app, ["track", clips[1], "-n", "12", "-t", "4", "-q", "--trunk", "off", "-o", str(off)])
    assert r.exit_code == 0, r.output
    assert json.loads((off / "metrics.json").read_text())["trunk_prior"] is None
    r = runner.invoke(app, ["track", clips[1], "-n", "12", "-t", "4", "-q", "--trunk", "never", "-o",
                            str(tmp_path / "bad")])
    assert r.exit_code == 2 and "trunk" in r.output and "Traceback" not in r.output


def test_bad_library_is_a_clean_error(data_dir, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "artrack-prior-library", "format_version": 7}')
    clip = str(data_dir / "bandai" / "raise-up-both-hands_normal_001.bvh")
    r = runner.invoke(app, ["track", clip, "-n", "4", "-t", "3", "-q", "-o", str(tmp_path / "r"),
                            "--library", str(bad)])
    assert r.exit_code == 2 and "bad.json" in r.output and "format version 7" in r.output
    r = runner.invoke(app, ["track", clip, "-n", "4", "-t", "3", "-q", "-o", str(tmp_path / "r"),
                            "--learn-from-clip", "--dynamics", "constant-velocity"])
    assert r.exit_code == 2 and "library" in r.output


@pytest.mark.parametrize("flags", [["--learn-from-clip", "--library", "x.json"]])
def test_one_prior_source_at_a_time(data_dir, tmp_path, flags):
    clip = str(data_dir / "bandai" / "raise-up-both-hands_normal_001.bvh")
    r = runner.invoke(app, ["track", clip, "-q", "-o", str(tmp_path / "r"), *flags])
    assert r.exit_code == 2 and "at most one" in r.output


def test_track_takes_the_hips_stance_from_the_start_pose_when_asked(data_dir, tmp_path):
    clip = str(data_dir / "bandai" / "raise-up-both-hands_normal_001.bvh")
    runs = {}
    for stance in ("library", "start"):
        out = tmp_path / stance
        r = runner.invoke(app, ["track", clip, "-n", "8", "-t", "3", "-q", "--stance", stance, "-o", str(out)])
        assert r.exit_code == 0, r.output
        runs[stance] = json.loads((out / "metrics.json").read_text())
        assert runs[stance]["config"]["stance"] == stance
    start = np.load(tmp_path / "start" / "estimate.npz")["theta"][0]  # row 0: the given start pose
    model = prepare_clip(clip, 3).model
    library, own = (dict(zip(runs[s]["trunk_prior"]["dofs"], runs[s]["trunk_prior"]["mean_rad"]))
                    for s in ("library", "start"))
    for n in ("l_hip.Rz", "l_hip.Ry", "r_hip.Rz", "r_hip.Ry"):
        assert own[n] == round(float(start[model.dof_names.index(n)]), 4)
    assert own["spine.Rx"] == library["spine.Rx"] and own["l_hip.Rz"] != library["l_hip.Rz"]
    r = runner.invoke(app, ["track", clip, "-n", "4", "-t", "3", "-q", "--stance", "wide", "-o", str(tmp_path / "bad")])
    assert r.exit_code == 2 and "stance" in r.output and "Traceback" not in r.output
