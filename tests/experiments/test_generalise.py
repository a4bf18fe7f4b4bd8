"""The leave-one-clip-out study's rows: every prior source, the regime chosen from the clouds, the cache."""

from __future__ import annotations

import os

from artrack.experiments.generalise import run_study


def test_loo_rows_and_cache(data_dir, tmp_path):
    paths = [str(data_dir / "bandai" / f) for f in ("bye_normal_001.bvh", "raise-up-both-hands_normal_001.bvh")]
    said = []
    kw = dict(priors=("projected",), particles=(10,), frames=5, clips=["bye_normal_001"], cache=tmp_path,
              progress=said.append)
    rows = run_study("loo", paths, **kw)
    assert [(r["source"], r["dynamics"], r["regime"]) for r in rows] == [
        ("library", "constant-velocity", None), ("clip", "random-walk", None),
        ("per-limb", "constant-velocity", None), ("regimes", "random-walk", "standing")]
    assert all(r["clip"] == "bye_normal_001" and r["frames"] == 5 and r["error_m"] > 0 for r in rows)
    assert sorted(os.listdir(tmp_path)) == ["regimes-without-bye_normal_001-root.json",
                                            "without-bye_normal_001-root.json"]
    assert "library without bye_normal_001" in said and "regimes without bye_normal_001" in said
    said.clear()
    again = run_study("loo", paths, **kw)  # the held-out libraries come from the cache: nothing is refitted
    assert not any("without" in s for s in said)
    assert [r["error_m"] for r in again] == [r["error_m"] for r in rows]
