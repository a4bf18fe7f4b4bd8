"""Shared fixtures: the shared motion-capture clips (tests skip when absent)."""

from __future__ import annotations

import os

import numpy as np
import pytest

# Numba's parallel kernels: two test workers on two cores share them.
os.environ.setdefault("NUMBA_NUM_THREADS", "2")

from hypothesis import settings  # noqa: E402

from artrack.bench.data import shared_data_dir  # noqa: E402

# On CI every property test draws the same examples (a red build is then
# reproducible); locally Hypothesis explores new ones on every run.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

DATA = shared_data_dir()
BANDAI = sorted((DATA / "bandai").glob("*.bvh")) if DATA else []
CMU = sorted((DATA / "cmu").glob("*.bvh")) if DATA else []
ALL_CLIPS = BANDAI + CMU

needs_data = pytest.mark.skipif(DATA is None, reason="shared motion-capture data folder not found")


@pytest.fixture(scope="session")
def data_dir():
    if DATA is None:
        pytest.skip("shared motion-capture data folder not found")
    return DATA


@pytest.fixture(scope="session")
def wave_path(data_dir):
    return data_dir / "bandai" / "wave-both-hands_normal_001.bvh"


@pytest.fixture(scope="session")
def wave_motion(wave_path):
    from artrack import read_bvh
    return read_bvh(wave_path)


@pytest.fixture(scope="session")
def wave_model(wave_motion):
    from artrack.core.humans import tracking_skeleton
    return tracking_skeleton(wave_motion)


def random_poses(skeleton, n, seed=0, span=1.0):
    """Uniform poses inside the box; unbounded DoFs drawn in [-span, span]."""
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(skeleton.lower), skeleton.lower, -span)
    hi = np.where(np.isfinite(skeleton.upper), skeleton.upper, span)
    return rng.uniform(lo, hi, size=(n, skeleton.n_dof))
