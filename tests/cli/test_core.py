"""The command line's core: --help, --version, bench, and BVH round trips of random layouts."""

from __future__ import annotations

import json
import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from artrack import __version__, read_bvh, write_bvh
from artrack.cli import app

runner = CliRunner()


def test_help_and_version():
    r = runner.invoke(app, ["--help"])
    assert r.exit_code == 0
    for command in ("track", "demo", "render", "sweep", "samples", "covariance", "simulate", "show-frame", "bench",
                    "inspect"):
        assert command in r.output
    r = runner.invoke(app, ["--version"])
    assert r.exit_code == 0 and r.output.strip() == f"artrack {__version__}"


def test_bench_kinematics_section_json(data_dir):
    r = runner.invoke(app, ["bench", "--json", "--section", "kinematics"])
    assert r.exit_code == 0, r.output
    res = json.loads(r.output)["kinematics"]
    assert res["particles"] == 1500 and res["dof"] == 28 and res["end_effectors"] == 15
    assert res["ms"] > 0
    if res.get("pinocchio_ms") is not None:  # the bench extra is installed
        assert res["max_abs_difference_jacobian"] < 1e-9


def test_bench_rejects_unknown_sections():
    r = runner.invoke(app, ["bench", "--section", "gpu"])
    assert r.exit_code == 2 and "unknown section" in r.output


ROTATIONS = ["".join(p) for p in itertools.permutations("XYZ")]


@st.composite
def bvh_texts(draw):
    """A random chain of 2-5 joints with random channel layouts and one or two frames."""
    n = draw(st.integers(2, 5))
    lines, channels = ["HIERARCHY"], []
    for j in range(n):
        order = draw(st.sampled_from(ROTATIONS))
        with_pos = j == 0 or draw(st.booleans())
        pos = [f"{a}position" for a in draw(st.permutations("XYZ"))] if with_pos else []
        rot = [f"{a}rotation" for a in order]
        # position channels may come after the rotations: they still act first (the BVH convention)
        chans = pos + rot if draw(st.booleans()) else rot + pos
        channels.append(chans)
        off = [draw(st.floats(-50, 50, allow_nan=False)) for _ in range(3)]
        ind = "\t" * j
        lines += [f"{ind}{'ROOT' if j == 0 else 'JOINT'} j{j}", f"{ind}{{", f"{ind}\tOFFSET {off[0]} {off[1]} {off[2]}",
                  f"{ind}\tCHANNELS {len(chans)} {' '.join(chans)}"]
    ind = "\t" * n
    lines += [f"{ind}End Site", f"{ind}{{", f"{ind}\tOFFSET 0 10 0", f"{ind}}}"]
    lines += ["\t" * j + "}" for j in reversed(range(n))]
    T = draw(st.integers(1, 2))
    total = sum(len(c) for c in channels)
    lines += ["MOTION", f"Frames: {T}", "Frame Time: 0.04"]
    for _ in range(T):
        vals = [draw(st.floats(-170, 170, allow_nan=False)) for _ in range(total)]
        lines.append(" ".join(f"{v:.6f}" for v in vals))
    return "\n".join(lines) + "\n"


@settings(max_examples=30, deadline=None)
@given(text=bvh_texts(), crlf=st.booleans())
def test_any_channel_layout_round_trips(tmp_path_factory, text, crlf):
    d = tmp_path_factory.mktemp("bvh")
    src = d / "a.bvh"
    src.write_bytes(text.replace("\n", "\r\n" if crlf else "\n").encode())
    m = read_bvh(src, scale=0.01)
    assert m.theta.shape[1] == sum(len(line.split()) - 2 for line in text.splitlines() if "CHANNELS" in line)
    out = d / "b.bvh"
    write_bvh(out, m)
    m2 = read_bvh(out, scale=0.01)
    np.testing.assert_allclose(m2.positions(), m.positions(), atol=1e-6)
