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


def bench_clip_or_builtin():
    """``(path, label)``: the benchmark clip's path, or ``(None, "built-in default motion")`` without data."""
    try:
        path = bench_clip_path()
    except FileNotFoundError:
        return None, "built-in default motion"
    return path, path.name


def bench_motion():
    """``(motion, path, label)``: the benchmark clip, or the built-in motion (``path`` None) without data."""
    from ..core.humans import default_motion
    from ..io.bvh import read_bvh

    try:
        path = bench_clip_path()
    except FileNotFoundError:
        return default_motion(), None, "built-in default motion"
    return read_bvh(path), path, BENCH_CLIP


def bench_model():
    """``(motion, tracking model, label)`` of :func:`bench_motion` (the built-in motion is its own model)."""
    from ..core.humans import tracking_skeleton

    motion, path, label = bench_motion()
    return motion, (motion.skeleton if path is None else tracking_skeleton(motion)), label
