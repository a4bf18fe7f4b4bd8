"""Compiled voxel cells of :func:`artrack.initialisation.person.voxel_downsample`, through a dense cell table.

The same numbers as the plain :func:`artrack.initialisation.person.voxel_downsample_reference`: a point ``p``
of a cloud with per-axis minimum ``lo`` lies in the cell ``k = floor((p - lo) / h)`` (int64 per axis), whose
flat key is ``(k0 * dims1 + k1) * dims2 + k2`` on a grid of ``dims = floor((hi - lo) / h) + 1`` cells per
axis (``hi`` the per-axis maximum: the largest key of an axis is the key of its largest coordinate, as
subtraction, division and floor are monotonic). The reference finds the occupied cells by sorting the keys
(``np.unique``), once per trial cell size of the size search; here a table of ``prod(dims)`` int32 stamps,
one per cell, marks them in one pass. A cell is occupied in trial ``epoch`` when its stamp equals ``epoch``,
so a new trial takes a new epoch and nothing is cleared between trials.

The centroids come in the reference's order (ascending flat key: a sweep of the table, or a sort of the
occupied cells' keys where the grid is sparse) with the reference's sums (``np.bincount`` with weights adds
each point to its cell's float64 total in input order, from 0.0; so do these loops), so the arrays are
bit-identical. Serial (the caller runs one frame a call). Shapes: the points as rows ``X`` (3, N) float64
C-contiguous (each coordinate's row is read at unit stride, which the compiler vectorises), metres; ``lo``
(3,); ``keys``, ``first`` (N,) int64; table (G,) int32 with ``G >= prod(dims)``.
"""
from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["occupied_cells", "cell_centroids"]

#: the table entries a sweep reads in the time a sort of the occupied cells' keys takes per key and halving:
#: a grid of at most ``SWEEP_PER_SORT * M * log2(M)`` cells is swept in key order, a larger one's keys sorted
SWEEP_PER_SORT = 4.0


@njit(cache=True, boundscheck=False, fastmath=False)
def occupied_cells(X, lo, h, dims1, dims2, table, epoch, keys, first):  # pragma: no cover - compiled
    """The number M of occupied cells of cell size ``h`` of the points ``X`` (3, N) with minimum ``lo`` (3,):
    writes each point's flat key to ``keys`` (N,) and the occupied cells' keys, in order of first sight, to
    ``first[:M]``, and stamps their table entries with ``epoch`` (a stamp no entry holds yet)."""
    x, y, z = X[0], X[1], X[2]
    lo0, lo1, lo2 = lo[0], lo[1], lo[2]
    for i in range(x.shape[0]):  # unit-stride rows, no branch: vectorised
        keys[i] = ((np.int64(np.floor((x[i] - lo0) / h)) * dims1 + np.int64(np.floor((y[i] - lo1) / h))) * dims2
                   + np.int64(np.floor((z[i] - lo2) / h)))
    m = 0
    for i in range(keys.shape[0]):
        key = keys[i]
        if table[key] != epoch:
            table[key] = epoch
            first[m] = key
            m += 1
    return m


@njit(cache=True, boundscheck=False, fastmath=False)
def cell_centroids(X, keys, first, m, table, epoch, size):  # pragma: no cover - compiled
    """The centroids (M, 3) of the M occupied cells of :func:`occupied_cells` (its ``keys``, ``first``, ``m``
    and stamp ``epoch``; ``size`` the grid's cells), in ascending key order, each the sum of its points in
    input order over their count. The table entries hold the cells' ranks in between and ``epoch`` again
    afterwards."""
    if size <= SWEEP_PER_SORT * m * np.log2(max(m, 2)):  # a small grid: its occupied cells in key order by a sweep
        cells = np.empty(m, np.int64)
        r = 0
        for key in range(size):
            if table[key] == epoch:
                table[key] = r
                cells[r] = key
                r += 1
    else:  # a sparse one: sort the keys of the occupied cells
        cells = np.sort(first[:m])
        for r in range(m):
            table[cells[r]] = r
    x, y, z = X[0], X[1], X[2]
    sums = np.zeros((m, 3))
    count = np.zeros(m, np.int64)
    for i in range(keys.shape[0]):
        c = table[keys[i]]
        count[c] += 1
        sums[c, 0] += x[i]
        sums[c, 1] += y[i]
        sums[c, 2] += z[i]
    out = np.empty((m, 3))
    for r in range(m):
        out[r, 0] = sums[r, 0] / count[r]
        out[r, 1] = sums[r, 1] / count[r]
        out[r, 2] = sums[r, 2] / count[r]
        table[cells[r]] = epoch
    return out
