"""A bounded mutation fuzz of real clips: whatever the damage, only BVHError escapes read_bvh.

Each case applies one to three mutations (a token deleted, duplicated,
swapped or replaced by a keyword or an extreme number, bytes deleted or
inserted, the file truncated) to a real recording cut to a few frames. A
file that still reads must hold finite poses and positions; warnings are
allowed. The seed is fixed and the number of cases bounded, so a failure
reproduces.
"""

from __future__ import annotations

import re
import time
import warnings

import numpy as np
import pytest

from artrack import BVHError, read_bvh

from ..conftest import DATA
from .bvh_corpus import make_bvh

NASTY = ["{", "}", "End", "Site", "JOINT", "ROOT", "CHANNELS", "OFFSET", "MOTION", "HIERARCHY", "Frames:",
         "Frame", "Time:", "1e308", "-1e308", "nan", "inf", "-1", "0", "99999999999", "3", "64", "65",
         "Xposition", "Wrotation", "\x00", "é", "1,5", "--", "\r", "\n"]
BUDGET_S = 1.5
MAX_CASES = 400


def _short_clip(text: str, frames: int = 12) -> str:
    head, motion = text.split("MOTION", 1)
    lines = [l for l in motion.splitlines() if l.strip()]
    keep = lines[2:2 + frames]
    return head + "MOTION\n" + f"Frames: {len(keep)}\n" + lines[1] + "\n" + "\n".join(keep) + "\n"


def _clips():
    clips = {"corpus-mixamo": make_bvh("mixamo", frames=6), "corpus-asf": make_bvh("asf", unit="cmu", frames=4)}
    if DATA is not None:
        for rel in ("bandai/wave-both-hands_normal_001.bvh", "cmu/131_01.bvh"):
            p = DATA / rel
            if p.exists():
                clips[rel] = _short_clip(p.read_text())
    return clips


def _mutate(text: str, rng: np.random.Generator) -> str:
    for _ in range(int(rng.integers(1, 4))):
        parts = re.split(r"(\s+)", text)
        toks = [i for i, t in enumerate(parts) if t and not t.isspace()]
        kind = int(rng.integers(0, 7))
        if not toks or kind == 6:  # truncate
            text = text[:int(rng.integers(0, len(text) + 1))]
            continue
        i = toks[int(rng.integers(len(toks)))]
        if kind == 0:
            parts[i] = ""
        elif kind == 1:
            parts[i] = parts[i] + " " + parts[i]
        elif kind == 2:
            j = toks[int(rng.integers(len(toks)))]
            parts[i], parts[j] = parts[j], parts[i]
        elif kind == 3:
            parts[i] = NASTY[int(rng.integers(len(NASTY)))]
        text = "".join(parts)
        if kind == 4:  # delete a few bytes
            a = int(rng.integers(0, max(len(text), 1)))
            text = text[:a] + text[a + int(rng.integers(1, 8)):]
        elif kind == 5:  # insert a keyword or number somewhere
            a = int(rng.integers(0, len(text) + 1))
            text = text[:a] + NASTY[int(rng.integers(len(NASTY)))] + text[a:]
    return text


@pytest.mark.parametrize("name", list(_clips()))
def test_only_bvh_errors_escape(tmp_path, name):
    base = _clips()[name]
    rng = np.random.default_rng(20261215)
    path = tmp_path / "fuzz.bvh"
    start = time.perf_counter()
    outcomes = {"read": 0, "error": 0}
    for case in range(MAX_CASES):
        if time.perf_counter() - start > BUDGET_S:
            break
        text = _mutate(base, rng)
        path.write_bytes(text.encode("utf-8", "surrogatepass"))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                m = read_bvh(path)
            except BVHError as exc:
                assert str(path) in str(exc)
                outcomes["error"] += 1
                continue
            except Exception as exc:  # pragma: no cover - the failure being looked for
                raise AssertionError(f"case {case}: {type(exc).__name__}: {exc}\n--- file:\n{text[:3000]}") from exc
        assert np.all(np.isfinite(m.theta))
        assert np.all(np.isfinite(m.positions(backend="numpy")))
        outcomes["read"] += 1
    assert outcomes["error"] > 0 and outcomes["read"] > 0, outcomes
