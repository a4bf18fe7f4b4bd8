"""How many threads the compiled kernels of a filter step use, and a context that sets it.

Numba's parallel loops (the likelihood's kernel, the forward kinematics, the prior's projection) share
their particles out to every thread of Numba's pool and wait, at the end of each loop, for the last
thread to finish. One step of the default pipeline runs dozens of such loops (every annealed layer, every
layer of the recovery's searches, each with its forward kinematics), most of them small. On a machine
whose cores are busy with other work a thread of the pool waits for the scheduler, and the loop with it:
for a small loop far longer than the loop's own work (docs/benchmarks.md, "Threads on a busy machine").
So:

* a call whose work is small (fewer than :data:`SMALL_WORK` particle–point pairs) runs on one thread
  (:func:`threads_for`);
* :func:`step_threads` gives the threads a whole filter step may use: all of Numba's pool, unless the
  machine is busy — its one-minute load average (:func:`os.getloadavg`) above its cores plus
  :data:`BUSY_MARGIN` — then one.

Every kernel gives the same numbers for every number of threads (each particle's sum runs over the points
in the same order; the threads only share out the particles), so this changes times, never results
(``tests/observation/test_threads.py``).
"""

from __future__ import annotations

import os
import time
from contextlib import contextmanager

__all__ = ["SMALL_WORK", "BUSY_MARGIN", "using_threads", "threads_for", "step_threads", "machine_busy"]

#: particle–point pairs below which a likelihood call runs on one thread
SMALL_WORK = 100_000
#: runnable processes beyond the machine's cores (the one-minute load average) at which it counts as busy
BUSY_MARGIN = 0.5
#: seconds a load-average reading is reused for
_LOAD_TTL = 1.0
_load_cache = [-1.0, False]  # (when it was read, busy)


def _pool_size() -> int:
    import numba

    return int(numba.config.NUMBA_NUM_THREADS)


def machine_busy() -> bool:
    """Whether other work keeps the machine's cores busy: the one-minute load average above the cores
    (:func:`os.cpu_count`) + :data:`BUSY_MARGIN`. False where the load average cannot be read."""
    now = time.monotonic()
    if now - _load_cache[0] < _LOAD_TTL:
        return bool(_load_cache[1])
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):  # not on every platform
        load = 0.0
    busy = load > (os.cpu_count() or 1) + BUSY_MARGIN
    _load_cache[0], _load_cache[1] = now, busy
    return busy


def step_threads(setting="auto") -> int:
    """The threads a filter step uses: ``setting`` an int ≥ 1 (at most Numba's pool), or "auto" (the
    whole pool, one thread while :func:`machine_busy`)."""
    pool = _pool_size()
    if setting == "auto":
        return 1 if machine_busy() else pool
    return max(1, min(int(setting), pool))


def threads_for(pairs: int) -> int | None:
    """1 for a call of fewer than :data:`SMALL_WORK` particle–point ``pairs``, else None (the threads set)."""
    return 1 if pairs < SMALL_WORK else None


@contextmanager
def using_threads(n: int | None):
    """Numba's kernels use ``n`` threads inside the block (None: as they were); the count is restored after."""
    import numba

    before = numba.get_num_threads()
    n = before if n is None else max(1, min(int(n), _pool_size()))
    if n == before:
        yield
        return
    numba.set_num_threads(n)
    try:
        yield
    finally:
        numba.set_num_threads(before)
