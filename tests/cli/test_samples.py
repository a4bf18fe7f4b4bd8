"""``artrack samples`` end to end (Fig. 2)."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from artrack.cli import app

from ..conftest import needs_data

runner = CliRunner()


def test_samples_all_default_motion(tmp_path):
    out, js = tmp_path / "fig.png", tmp_path / "fig.json"
    r = runner.invoke(app, ["samples", "--prior", "all", "--count", "12", "--out", str(out), "--json-out", str(js)])
    assert r.exit_code == 0, r.output
    assert out.stat().st_size > 10_000
    data = json.loads(js.read_text())
    assert data.pop("format") == "artrack-sample-spread"  # what marks it as artrack's (issue 34)
    assert set(data) == {"angular", "projected", "tangent"}
    for prior in data.values():
        chains = prior["chains"]
        assert set(chains) == {"torso", "left_arm", "right_arm", "left_leg", "right_leg"}
        assert [e["name"] for e in chains["left_arm"]] == ["pelvis", "l_shoulder", "l_elbow", "l_wrist"]
        assert all(e["std_m"] >= 0 for c in chains.values() for e in c)
    arm = data["angular"]["chains"]["right_arm"]
    assert arm[3]["std_m"] > arm[2]["std_m"] > arm[1]["std_m"]


@needs_data
def test_samples_real_clip_with_scales(tmp_path, data_dir):
    clip = data_dir / "bandai" / "wave-both-hands_normal_001.bvh"
    js = tmp_path / "p.json"
    base = ["samples", str(clip), "--prior", "projected", "--count", "40", "--frame", "100",
            "--out", str(tmp_path / "p.png"), "--json-out", str(js)]
    r = runner.invoke(app, base)
    assert r.exit_code == 0, r.output
    free = json.loads(js.read_text())["projected"]["chains"]["left_leg"][-1]["std_m"]
    r = runner.invoke(app, base + ["--scale", "l_ankle=0.05", "--scale", "r_ankle=0.05"])
    assert r.exit_code == 0, r.output
    still = json.loads(js.read_text())["projected"]["chains"]["left_leg"][-1]["std_m"]
    assert still < free


@pytest.mark.parametrize("args, message", [
    (["--count", "0"], "--count"),
    (["--prior", "gaussian"], "--prior"),
    (["--frame", "100000"], "--frame must be in"),
    (["--frame", "-1"], "--frame"),
    (["--scale", "l_ankle=-2"], "FACTOR must be"),
    (["--scale", "nose=0.5"], "unknown names"),
    (["/nonexistent/clip.bvh"], "error"),
])
def test_samples_bad_arguments(tmp_path, args, message):
    r = runner.invoke(app, ["samples", "--out", str(tmp_path / "x.png")] + args)
    assert r.exit_code == 2
    assert message in r.output


def test_samples_takes_a_list_of_priors(tmp_path):
    js = tmp_path / "two.json"
    r = runner.invoke(app, ["samples", "--prior", "tangent,angular", "--count", "5", "-o", str(tmp_path / "two.png"),
                            "--json-out", str(js)])
    assert r.exit_code == 0, r.output
    assert list(json.loads(js.read_text())) == ["format", "tangent", "angular"]
