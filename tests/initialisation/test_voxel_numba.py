"""The compiled voxel downsampling (dense cell table) against the plain reference, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from artrack.errors import PointCloudError
from artrack.initialisation import person
from artrack.initialisation.person import _cells_reference, _Grid, voxel_downsample, voxel_downsample_reference


def same(a, b):
    return a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)


def clouds(rng, n):
    """Clouds of n points of many kinds: boxes, surfaces, clusters, lines, far from the origin, duplicated."""
    u = rng.uniform(-1, 1, size=(n, 3))
    yield "box", u * rng.uniform(0.1, 3, size=3)
    yield "plane", np.c_[u[:, :2] * 2, rng.normal(0, 0.005, n)]
    s = rng.normal(size=(n, 3))
    yield "shell", s / np.linalg.norm(s, axis=1, keepdims=True) * 0.8 + rng.normal(0, 0.003, (n, 3))
    centres = rng.uniform(-2, 2, size=(5, 3))
    yield "clusters", centres[rng.integers(0, 5, n)] + rng.normal(0, 0.05, (n, 3))
    yield "line", np.outer(rng.uniform(-1, 1, n), rng.normal(size=3))
    yield "far", u + np.array([-1e4, 3e5, 7.25])
    yield "negative", u * 0.3 - 5.0
    yield "duplicated", np.repeat(u[: max(n // 10, 1)], 10, axis=0)[:n]
    yield "grid-aligned", np.round(u * 20) / 20  # points on cell edges
    yield "equal", np.full((n, 3), 0.37)


@pytest.mark.parametrize("seed", range(6))
def test_the_size_search_gives_the_reference_arrays(seed):
    rng = np.random.default_rng(seed)
    for n in (2, 37, 1500, 1501, 4000):
        for name, P in clouds(rng, n):
            for max_points in (1, 2, 50, 1000, 1500, 3999):
                a, b = voxel_downsample(P, max_points), voxel_downsample_reference(P, max_points)
                assert same(a, b), (seed, n, name, max_points)


@pytest.mark.parametrize("seed", range(4))
def test_a_given_voxel_gives_the_reference_arrays(seed):
    rng = np.random.default_rng(100 + seed)
    for n in (1, 2, 300, 3000):
        for name, P in clouds(rng, n):
            for voxel in (1e-4, 0.01, 0.03, 0.05, 0.5, 7.0, 1e6, np.inf):
                a, b = voxel_downsample(P, voxel=voxel), voxel_downsample_reference(P, voxel=voxel)
                assert same(a, b), (seed, n, name, voxel)


def test_every_trial_size_on_one_grid_counts_and_averages_as_the_reference():
    """One table serves trials that grow and shrink the grid; each count and centroid set is the reference's."""
    rng = np.random.default_rng(7)
    for name, P in clouds(rng, 2500):
        grid = _Grid(P)
        sizes = rng.uniform(0.002, 0.5, size=12)
        for h in sizes:
            inv = _cells_reference(P, h)
            m = grid.count(h)
            assert type(m) is np.int64 and m == inv.max() + 1, (name, h)
        for h in (sizes[-1], sizes[3], sizes[0]):  # the kept keys, then fresh ones
            assert same(grid.centroids(h), person._centroids_reference(P, _cells_reference(P, h))), (name, h)


def test_the_dense_table_is_used_for_body_sized_clouds_and_the_sort_for_vast_grids(monkeypatch):
    rng = np.random.default_rng(3)
    P = rng.uniform([-0.4, 0.0, -0.3], [0.4, 1.8, 0.3], size=(16000, 3))
    wide = np.r_[P, [[5e3, 0.0, 0.0]]]  # one far point: 0.03 m cells would make ~10^11 cells
    want = {key: voxel_downsample_reference(*args) for key, args in
            {"search": (P, 1500), "voxel": (P, None, 0.03), "wide": (wide, None, 0.03)}.items()}
    calls = []
    plain = person._cells_reference
    monkeypatch.setattr(person, "_cells_reference", lambda *a: calls.append(1) or plain(*a))
    assert same(voxel_downsample(P, 1500), want["search"]) and same(voxel_downsample(P, voxel=0.03), want["voxel"])
    assert calls == []
    assert same(voxel_downsample(wide, voxel=0.03), want["wide"]) and calls == [1]


def test_inputs_of_every_form_give_the_reference_arrays():
    rng = np.random.default_rng(11)
    P = rng.normal(size=(3000, 3))
    cases = [
        ((P[::2],), {}),  # a strided view
        ((np.asfortranarray(P),), {}),
        ((P.astype(np.float32),), {}),
        ((P.ravel(),), {}),  # flat (3N,)
        ((P.tolist(), 700), {}),
        ((P, 1500.0), {}),
        ((P, np.float32(1500)), {}),
        ((P, np.int32(900)), {}),
        ((P,), {"voxel": 1}),
        ((P,), {"voxel": np.float32(0.07)}),
        ((P,), {"voxel": np.longdouble(0.07)}),  # divides in long double: the reference's own way
        ((P,), {"voxel": True}),
        ((np.zeros((0, 3)),), {}),
        ((np.zeros((0, 3)),), {"voxel": 0.1}),
        ((P[:1],), {"voxel": 0.1}),
        ((P[:1], 1), {}),
        ((P[:2], 1), {}),
    ]
    ro = P.copy()
    ro.flags.writeable = False
    cases.append(((ro,), {}))
    for args, kwargs in cases:
        a, b = voxel_downsample(*args, **kwargs), voxel_downsample_reference(*args, **kwargs)
        assert same(a, b), (np.shape(args[0]), args[1:], kwargs)
    out = voxel_downsample(P, 3000)  # at most max_points: returned as it is (a view of the input)
    assert same(out, P) and np.shares_memory(out, P) and np.shares_memory(voxel_downsample_reference(P, 3000), P)


def test_non_finite_points_give_the_reference_arrays():
    rng = np.random.default_rng(5)
    for bad in (np.nan, np.inf, -np.inf):
        P = rng.normal(size=(2000, 3))
        P[17, 1] = bad
        with np.errstate(invalid="ignore"):
            for args, kwargs in (((P, 500), {}), ((P,), {"voxel": 0.2})):
                try:
                    b = voxel_downsample_reference(*args, **kwargs)
                except Exception as err:  # the reference's own failure, whatever it is
                    with pytest.raises(type(err)):
                        voxel_downsample(*args, **kwargs)
                else:
                    assert same(voxel_downsample(*args, **kwargs), b), (bad, kwargs)
    huge = np.array([[-1e308, 0.0, 0.0], [1e308, 1.0, 1.0]] * 10)  # the extent overflows to inf
    with np.errstate(invalid="ignore", over="ignore"):
        assert same(voxel_downsample(huge, voxel=0.5), voxel_downsample_reference(huge, voxel=0.5))


@pytest.mark.parametrize("kwargs", [{"max_points": 0}, {"max_points": -3}, {"max_points": 0.5}, {"voxel": 0.0},
                                    {"voxel": -1.0}, {"voxel": np.nan}])
def test_bad_sizes_raise_the_reference_errors(kwargs):
    P = np.random.default_rng(0).normal(size=(100, 3))
    with pytest.raises(PointCloudError) as ref:
        voxel_downsample_reference(P, **kwargs)
    with pytest.raises(PointCloudError, match=str(ref.value).replace("(", r"\(").replace(")", r"\)")):
        voxel_downsample(P, **kwargs)


coords = st.floats(-50, 50, allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=50, deadline=None)
@given(P=arrays(np.float64, st.tuples(st.integers(1, 400), st.just(3)), elements=coords),
       max_points=st.integers(1, 300), voxel=st.one_of(st.none(), st.floats(1e-3, 100.0)))
def test_property_any_cloud_gives_the_reference_arrays(P, max_points, voxel):
    if voxel is None:
        assert same(voxel_downsample(P, max_points), voxel_downsample_reference(P, max_points))
    else:
        assert same(voxel_downsample(P, voxel=voxel), voxel_downsample_reference(P, voxel=voxel))


def test_the_real_fused_clouds_give_the_reference_arrays(data_dir):
    from artrack.bench.data import bench_clip_or_builtin
    from artrack.experiments.strangers import simulate_stranger

    path, _ = bench_clip_or_builtin()
    s = simulate_stranger(path, frames=3, points=2000, cameras=8)
    s1 = simulate_stranger(path, frames=2, points=1000, cameras=1, floor=True, turn_deg=40.0)
    for P in s["clouds"] + s1["clouds"]:
        for max_points in (300, 1500, 3000):
            assert same(voxel_downsample(P, max_points), voxel_downsample_reference(P, max_points))
        for voxel in (0.03, 0.05):
            assert same(voxel_downsample(P, voxel=voxel), voxel_downsample_reference(P, voxel=voxel))


def test_swept_and_sorted_cell_orders_and_both_table_limits_give_the_reference_arrays():
    """The occupied cells come in key order from a sweep of a small grid's table or a sort of a sparse one's
    keys; a grid over DENSE_CELLS_PER_POINT cells a point is sorted by the reference."""
    from artrack.initialisation._voxel_numba import SWEEP_PER_SORT

    rng = np.random.default_rng(21)
    box = rng.uniform(0, 1, size=(3000, 3))
    blobs = np.r_[rng.normal(0, 0.01, (1500, 3)), rng.normal(0, 0.01, (1500, 3)) + [0.4, 0.3, 0.2]]
    seen = set()
    for P, voxel in ((box, 0.1), (box, 0.05), (blobs, 0.01), (blobs, 0.02), (box, 0.004)):
        grid = _Grid(P)
        dims = grid._dims(voxel)
        if dims is None:
            seen.add("reference")
        else:
            size, m = int(np.prod(dims)), int(grid.count(voxel))
            seen.add("sweep" if size <= SWEEP_PER_SORT * m * np.log2(max(m, 2)) else "sort")
        assert same(voxel_downsample(P, voxel=voxel), voxel_downsample_reference(P, voxel=voxel)), voxel
    assert seen == {"sweep", "sort", "reference"}
