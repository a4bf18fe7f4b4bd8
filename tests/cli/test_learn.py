"""``artrack learn`` and ``artrack track --priors``/the bundled library, end to end on shared clips."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from artrack.cli import app
from artrack.models.priors.library import load_library

runner = CliRunner()


def test_learn_then_track_with_priors(data_dir, tmp_path):
    clips = [str(data_dir / "bandai" / f) for f in ("bye_normal_001.bvh", "raise-up-both-hands_normal_001.bvh")]
    lib_path = tmp_path / "priors.json"
    r = runner.invoke(app, ["learn", *clips, "--out", str(lib_path), "--no-calibrate", "--quiet",
                            "--attribution", "Bandai Namco Research Motion Dataset, CC BY-NC 4.0"])
    assert r.exit_code == 0, r.output
    lib = load_library(lib_path)
    assert [c["name"] for c in lib.provenance["clips"]] == ["bye_normal_001", "raise-up-both-hands_normal_001"]
    assert lib.provenance["attribution"] == ["Bandai Namco Research Motion Dataset, CC BY-NC 4.0"]
    for extra, source in ((["--priors", str(lib_path)], f"library:{lib_path} (2 clips)"),
                          ([], "regimes:artrack-"),
                          (["--pooled"], "library:artrack-"),
                          (["--learn-from-clip"], "clip:")):
        out = tmp_path / ("run" + "".join(extra).replace("/", "_")[-20:])
        r = runner.invoke(app, ["track", clips[1], "-n", "12", "-t", "4", "--prior", "angular", "-q",
                                "-o", str(out), *extra])
        assert r.exit_code == 0, r.output
        m = json.loads((out / "metrics.json").read_text())
        assert m["prior_source"].startswith(source)
        # the default regimes: a person raising both hands in place gets the in-place random walk
        assert m["dynamics"] == ("constant-velocity" if extra[:1] in (["--priors"], ["--pooled"]) else "random-walk")
        assert ("regime" in m) == (extra == [])
        assert m["camera_placement"]["mode"] == "front" and m["out_of_view_frames"] == []
        if not extra:  # the bundled two regimes: a person raising both hands stands
            assert m["regime"]["regime"] == "standing" and m["prior_source"].endswith(": standing")


def test_bad_library_is_a_clean_error(data_dir, tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "artrack-prior-library", "format_version": 7}')
    clip = str(data_dir / "bandai" / "raise-up-both-hands_normal_001.bvh")
    r = runner.invoke(app, ["track", clip, "-n", "4", "-t", "3", "-q", "-o", str(tmp_path / "r"),
                            "--priors", str(bad)])
    assert r.exit_code == 2 and "bad.json" in r.output and "format version 7" in r.output
    r = runner.invoke(app, ["track", clip, "-n", "4", "-t", "3", "-q", "-o", str(tmp_path / "r"),
                            "--learn-from-clip", "--dynamics", "constant-velocity"])
    assert r.exit_code == 2 and "library" in r.output


@pytest.mark.parametrize("flags", [["--learn-from-clip", "--priors", "x.json"]])
def test_one_prior_source_at_a_time(data_dir, tmp_path, flags):
    clip = str(data_dir / "bandai" / "raise-up-both-hands_normal_001.bvh")
    r = runner.invoke(app, ["track", clip, "-q", "-o", str(tmp_path / "r"), *flags])
    assert r.exit_code == 2 and "at most one" in r.output
