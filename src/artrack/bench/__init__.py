"""Benchmarks behind ``artrack bench``: one module a section, each with ``run() -> dict``.

A section measures one kernel on real data (the tracking skeleton of
``wave-both-hands_normal_001.bvh`` from the shared data folder, or the built-in
motion when the folder is absent) against a reference or an outside library
in the same run, so that the ratios are independent of the machine.
Sections are listed in :data:`SECTIONS`, in the order they run.
"""

from __future__ import annotations

import importlib
import time

import numpy as np
from ..errors import ArgumentError

SECTIONS = ("kinematics", "projection", "likelihood", "step", "priors", "init")


def available() -> list[str]:
    """Sections whose module exists."""
    out = []
    for name in SECTIONS:
        try:
            importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
            continue
        out.append(name)
    return out


def run_section(name: str) -> dict:
    if name not in SECTIONS:
        raise ArgumentError(f"unknown benchmark section {name!r}; choose from {', '.join(SECTIONS)}")
    module = importlib.import_module(f"{__name__}.{name}")
    return module.run()


def best_of(fn, repeat: int = 7, number: int = 1) -> float:
    """Best wall time of ``fn()`` in milliseconds over ``repeat`` rounds of ``number`` calls.

    The minimum is the estimate least disturbed by other processes.
    """
    fn()  # warm-up: compilation, caches
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best * 1e3
