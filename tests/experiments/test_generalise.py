"""The leave-one-clip-out study's rows: every prior source, the regime chosen from the clouds, the cache."""

from __future__ import annotations

import os
import stat

import numpy as np
import pytest

from artrack.errors import ArgumentError, ArtrackError
from artrack.experiments.generalise import _config, clip_name, run_study, split_start
from artrack.tracking.config import USER_LAYERS, USER_RECOVERY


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


def test_the_cache_never_writes_over_a_special_or_a_users_file(data_dir, tmp_path):
    """A FIFO where a held-out library would go is refused, not replaced; a user's file there is not
    overwritten (it is read as a library, and refused as one)."""
    paths = [str(data_dir / "bandai" / f) for f in ("bye_normal_001.bvh", "raise-up-both-hands_normal_001.bvh")]
    kw = dict(priors=("projected",), particles=(10,), frames=3, clips=["bye_normal_001"], cache=tmp_path)
    fifo = tmp_path / "without-bye_normal_001-root.json"
    os.mkfifo(fifo)
    with pytest.raises(ArgumentError, match="--cache .*named pipe"):
        run_study("loo", paths, **kw)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    fifo.unlink()
    fifo.write_text("my notes\n")
    with pytest.raises(ArtrackError, match="without-bye_normal_001-root.json"):
        run_study("loo", paths, **kw)
    assert fifo.read_text() == "my notes\n"


def test_loo_with_the_users_settings(data_dir, tmp_path):
    """settings="user": the regime library against the clip's own variances, both as artrack track tracks
    (annealed layers, the recovery), the clip's with the same skin, rays and trunk prior as the library's."""
    paths = [str(data_dir / "bandai" / f) for f in ("bye_normal_001.bvh", "raise-up-both-hands_normal_001.bvh")]
    rows = run_study("loo", paths, priors=("angular",), particles=(10,), frames=4, clips=["bye_normal_001"],
                     cache=tmp_path, settings="user")
    assert [(r["source"], r["layers"]) for r in rows] == [("regimes", USER_LAYERS), ("clip", USER_LAYERS)]
    assert "regimes-learn-without-bye_normal_001-root.json" in os.listdir(tmp_path)
    assert all(r["prior"] == "angular" and r["frames"] == 4 and np.isfinite(r["error_m"]) for r in rows)


def test_the_settings_of_a_run():
    paper = _config("paper", "clip", "projected", 50, None)
    assert (paper.layers, paper.recovery, paper.trunk, paper.rays, paper.head) == (1, False, "auto", "auto", "auto")
    lib = _config("user", "regimes", "tangent", 50, None)
    assert (lib.prior, lib.particles, lib.layers, lib.recovery, lib.trunk) == ("tangent", 50, USER_LAYERS,
                                                                                USER_RECOVERY, "auto")
    clip = _config("user", "clip", "tangent", 50, 2)
    assert (clip.layers, clip.recovery, clip.trunk, clip.rays, clip.head) == (2, USER_RECOVERY, "on", "camera",
                                                                              "measured")
    with pytest.raises(ArgumentError, match="settings must be one of paper, user"):
        run_study("loo", [], settings="fast")


def test_a_clip_may_start_later():
    assert split_start("a/b/131_01.bvh@1") == ("a/b/131_01.bvh", 1)
    assert split_start("x.bvh") == ("x.bvh", 0)
    assert split_start("takes@home/x.bvh") == ("takes@home/x.bvh", 0)
    assert clip_name("a/131_01.bvh@1") == "131_01"
    for bad, why in (("x.bvh@one", "must be an integer"), ("x.bvh@-2", "must be >= 0")):
        with pytest.raises(ArgumentError, match=why):
            split_start(bad)
