"""Compile (or load) the Numba kernels before anything is timed, and say so when it takes a while.

The filter's kernels (forward kinematics, the likelihood, the projection's
solver, the tangent prior) are Numba functions cached on disk
(``cache=True``, ``__pycache__/*.nbi``/``*.nbc`` beside their modules). The
first run on a machine compiles them — about a minute on two cores — and a
speed measured over that run is the compiler's, not the tracker's (the first
``artrack demo`` of a fresh clone reported 5.7 frames/s for a prior that runs
at ~350). :func:`warm_up` therefore tracks a three-frame slice of the clip with
a handful of particles — the very code path of the real run, so every kernel
and every type signature it needs is compiled — before the real run starts
its clock. Later calls in the same process for the same prior cost nothing;
in a new process, loading the cached kernels takes a second or two.

Whether this call compiles is not known in advance (Numba's cache is keyed by
signature, CPU and source), so it is timed: when the warm-up is still running
after :data:`NOTICE_AFTER_S` seconds, a note goes to the terminal (standard
error) saying that the kernels are being compiled and that this happens on
the first run only; when it finishes, another says how long it took — told
apart, through the dispatchers' own statistics (``cache_misses``), from a
slow load of kernels that were in the cache after all.
"""

from __future__ import annotations

import sys
import threading
import time
from contextlib import contextmanager
from dataclasses import replace

__all__ = ["warm_up", "announcing_compilation", "NOTICE_AFTER_S"]

#: a warm-up still running after this many seconds is compiling, not loading the cache
NOTICE_AFTER_S = 3.0

_WARM: set = set()
_LOCK = threading.Lock()


def _say(text: str) -> None:
    try:
        print(f"artrack: {text}", file=sys.stderr, flush=True)
    except (OSError, ValueError):  # a closed stream must not stop a run
        pass


def _compilations() -> int:
    """How many kernel signatures of artrack's Numba modules were compiled (not loaded) so far."""
    n = 0
    for name, mod in list(sys.modules.items()):
        if not (name.startswith("artrack.") and name.endswith("_numba")):
            continue
        for obj in list(vars(mod).values()):
            stats = getattr(obj, "stats", None)
            misses = getattr(stats, "cache_misses", None)
            if misses is not None and hasattr(obj, "py_func"):
                n += sum(list(misses.values()))
    return n


@contextmanager
def _announced(start: str, end, *, only_if_compiling: bool):
    """Run the block; when it is still running after :data:`NOTICE_AFTER_S` seconds (and, with
    ``only_if_compiling``, has compiled a kernel by then) say ``start``, and when it ends ``end(seconds,
    compiled)``: whether it compiled, from the dispatchers' own statistics."""
    done = threading.Event()
    noticed = []
    before = _compilations()

    def compiled() -> bool:
        try:
            return _compilations() > before
        except RuntimeError:  # a module's namespace changed while it was read: a kernel is being made
            return True

    def notice():
        if not done.wait(NOTICE_AFTER_S) and (not only_if_compiling or compiled()):
            noticed.append(True)
            _say(start)

    watcher = threading.Thread(target=notice, daemon=True)
    t0 = time.perf_counter()
    watcher.start()
    try:
        yield
    finally:
        done.set()
        watcher.join()
        if noticed:
            _say(end(time.perf_counter() - t0, compiled()))


def announcing_compilation(what: str):
    """A context that runs its block, saying on the terminal when it compiles artrack's Numba kernels: a note
    when it is still running after :data:`NOTICE_AFTER_S` seconds and has compiled a kernel by then (a slow
    block that only loads cached kernels says nothing), and another with the seconds it took. ``what``: e.g.
    "the start"."""
    return _announced(f"compiling the Numba kernels of {what} (first run on this machine only; later runs load "
                      f"them from the cache)...", lambda seconds, _: f"kernels of {what} compiled in {seconds:.0f} s",
                      only_if_compiling=True)


def warm_up(clip, config, learn_from=None, track=None, *, library=None, dynamics: str = "random-walk",
            prior=None) -> float:
    """Run ``config``'s kernels once on a three-frame slice of ``clip``; seconds spent (0 when already warm).

    ``track`` is :func:`artrack.tracking.run.run_tracking` (passed in to
    avoid an import cycle); it is called with ``warm_up=False`` and the run's
    own prior source (``library`` / ``dynamics`` / ``prior``, else ``learn_from``
    or the clip), so that a clip without a recording (a stranger's clouds) warms up too.
    """
    key = (config.prior, config.solver, config.estimator, config.resampling, config.precision)
    with _LOCK:
        if key in _WARM:
            return 0.0
        if clip.n_frames < 2:
            return 0.0
        n = min(3, clip.n_frames)
        short = replace(clip, theta=clip.theta[:n], points=list(clip.points[:n]),
                        truth=None if clip.truth is None else clip.truth[:n])
        small = replace(config, particles=min(4, config.particles))

        def end(seconds, compiled):
            return f"kernels {'compiled' if compiled else 'loaded from the cache'} in {seconds:.0f} s; the speeds " \
                   "reported exclude it"

        t0 = time.perf_counter()
        with _announced(f"compiling the Numba kernels for the {config.prior} prior (first run on this machine only, "
                        f"about a minute; later runs load them from the cache)...", end, only_if_compiling=False):
            if library is not None or prior is not None:
                track(short, small, 0, library=library, dynamics=dynamics, prior=prior, warm_up=False)
            else:  # variances from the whole clip (or the given one): three frames would not make a prior
                track(short, small, 0, learn_from=clip if learn_from is None else learn_from, warm_up=False)
        seconds = time.perf_counter() - t0
        _WARM.add(key)
        return seconds
