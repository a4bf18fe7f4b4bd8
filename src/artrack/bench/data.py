"""The benchmarks' input: the clip they measure on, found in the shared data folder."""

from __future__ import annotations

import os
from pathlib import Path

BENCH_CLIP = "wave-both-hands_normal_001.bvh"


def shared_data_dir() -> Path | None:
    """The shared motion-capture folder: ``$ARTRACK_DATA`` or ``../shared/data`` above the checkout."""
    env = os.environ.get("ARTRACK_DATA")
    candidates = [Path(env)] if env else []
    here = Path(__file__).resolve()
    candidates += [p / "shared" / "data" for p in here.parents] + [Path.cwd().parent / "shared" / "data",
                                                                    Path.cwd() / "shared" / "data"]
    for c in candidates:
        if (c / "bandai").is_dir():
            return c
    return None


def bench_clip_path() -> Path:
    d = shared_data_dir()
    if d is None:
        raise FileNotFoundError("the benchmark clip needs the shared data folder; set ARTRACK_DATA to the "
                                "folder holding bandai/ and cmu/")
    return d / "bandai" / BENCH_CLIP
