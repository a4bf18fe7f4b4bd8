"""Issue 31, the headless skeleton: a chain that ends at the neck gets a head synthesised along the neck."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from typer.testing import CliRunner

from artrack import forward_kinematics, ground_truth_positions, read_bvh, tracking_skeleton
from artrack.cli.app import app
from artrack.core.joint_map import map_joints

from . import bvh_corpus
from .bvh_corpus import ADULT, make_bvh, write

runner = CliRunner()


def _headless(tmp_path, end_site: bool = True, height_m: float = 1.75):
    """A Mixamo-named BVH whose chain ends at ``mixamorig:Neck`` (its End Site 6 % of the height above it)."""
    family = {k: v for k, v in bvh_corpus.FAMILIES["mixamo"].items() if k != "head"}
    bvh_corpus.FAMILIES["headless-test"] = family
    try:
        text = make_bvh("headless-test", height_m=height_m, unit="cm", frames=6)
    finally:
        del bvh_corpus.FAMILIES["headless-test"]
    end = "\n".join(["", "\t\t\t\tEnd Site", "\t\t\t\t{", f"\t\t\t\t\tOFFSET 0.000000 {0.06 * height_m * 100:.6f} "
                     "0.000000", "\t\t\t\t}"]) if end_site else ""
    text, n = re.subn(r"(JOINT mixamorig:Neck\n\t*\{\n\t*OFFSET [^\n]*\n\t*CHANNELS [^\n]*)", r"\1" + end, text)
    assert n == 1 and "Head" not in text
    return write(tmp_path, text, "headless.bvh")


@pytest.mark.parametrize("end_site", [True, False])
def test_a_head_is_synthesised_along_the_neck(tmp_path, end_site):
    m = read_bvh(_headless(tmp_path, end_site))
    mapping = map_joints(m.skeleton.joint_names, parents=m.skeleton.parents)
    assert mapping.how["head"] == "synthesised" and mapping.complete
    assert mapping.synthesised["head"] == (("mixamorig:Neck", "mixamorig:Neck_end") if end_site
                                           else ("mixamorig:Spine1", "mixamorig:Neck"))
    model = tracking_skeleton(m)
    gt = ground_truth_positions(m, model)
    neck, head, pelvis = (gt[:, model.index(p)] for p in ("neck", "head", "pelvis"))
    # beyond the neck, by the built-in human's head / torso proportion (0.16 / 0.50) of this (median) torso
    torso = np.linalg.norm(neck - pelvis, axis=-1)
    np.testing.assert_allclose(np.linalg.norm(head - neck, axis=-1), 0.32 * np.median(torso), rtol=1e-4)
    # along the neck's direction: its End Site's, or the bone into it
    pos = m.upright_positions()
    a, b = (pos[:, m.skeleton.index(n)] for n in mapping.synthesised["head"])
    u, v = (head - neck), (b - a)
    cos = np.sum(u * v, axis=-1) / np.linalg.norm(u, axis=-1) / np.linalg.norm(v, axis=-1)
    assert np.all(cos > 1 - 1e-9)
    rest = forward_kinematics(model, model.zero_pose())
    assert rest[model.index("head"), 1] > rest[model.index("neck"), 1]
    # a neck of a body 1.75 m tall: the head point lands near where a recorded head joint would be
    want = (ADULT["head"][1][1] - ADULT["neck"][1][1]) * 1.75
    assert abs(np.linalg.norm(rest[model.index("head")] - rest[model.index("neck")]) - want) < 0.06


def test_inspect_reports_the_synthesised_head(tmp_path):
    path = _headless(tmp_path)
    r = runner.invoke(app, ["inspect", str(path)])
    assert r.exit_code == 0, r.output
    line = next(x for x in r.output.splitlines() if x.strip().startswith("head"))
    assert re.search(r"synthesised along the neck \(mixamorig:Neck -> mixamorig:Neck_end\), 0\.\d\d m", line), line
    assert "  built" in r.output
    r = runner.invoke(app, ["inspect", str(path), "--json"])
    head = json.loads(r.output)["mapping"]["head"]
    assert head["how"] == "synthesised" and head["recipe"].startswith("lerp(mixamorig:Neck,mixamorig:Neck_end,")
    assert 0.1 < head["length_m"] < 0.3


def test_a_headless_clip_is_tracked_end_to_end(tmp_path):
    path = _headless(tmp_path)
    out = tmp_path / "run"
    r = runner.invoke(app, ["track", str(path), "--out", str(out), "-n", "30", "--frames", "4", "--layers", "1",
                            "--no-recovery", "--quiet"])
    assert r.exit_code == 0, r.output
    with np.load(out / "estimate.npz") as z:
        assert z["positions"].shape == (4, 16, 3) and "head" in list(z["joint_names"])
        assert np.all(np.isfinite(z["truth"]))
    m = json.loads((out / "metrics.json").read_text())
    assert m["error_m"] is not None and m["error_m"] < 0.3
