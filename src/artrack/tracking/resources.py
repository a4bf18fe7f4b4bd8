"""What a run needs, checked against what the machine has, before any work; and the physical ranges of options.

Memory. A tracking run's peak memory grows with the particles N, the points a
frame K and the frames T (with the model's size fixed by the human skeleton):

    bytes ≈ BASE + N · PER_PARTICLE + K · PER_POINT + T · K · PER_STORED_POINT

``PER_PARTICLE`` covers the largest temporaries of one filter step — the
particles and their copies in prediction and resampling, the forward
kinematics of every particle, the projected prior's Jacobians (N, 3L, D) and
the likelihood kernel's structure-of-arrays copy of every particle's bones
(N, B, 10); ``PER_POINT`` the likelihood's candidate lists (K, B) and the
simulated camera's per-frame buffers; ``PER_STORED_POINT`` the point clouds
kept for the whole sequence ((T, K, 3) float64, in the client and in every
worker of a sweep). The constants come from the growth of the peak resident
memory (``ru_maxrss``) of one run of the built-in motion after a warm-up run:
the tangent prior, the hungriest, took 21.5 KiB a particle (337 MiB for 16,000
particles; the angular and projected priors 2.6-3.3 KiB), and 20,000 points a
frame took under 0.4 KiB a point; the constants round these up by half, so
the estimate is an upper bound for the human skeletons artrack builds.

The machine's memory is what ``/proc/meminfo`` calls ``MemAvailable``, lowered
to what a cgroup (a container's ``memory.max``) still allows, else
``os.sysconf``'s available pages. :func:`check_memory` refuses a run that needs
more, with the numbers, unless ``force``.

Ranges (:func:`check_sigma_tau`): the likelihood's noise scale σ and threshold
τ in [1e-4, 10] metres (a tenth of a millimetre to ten metres: below, σ² under-
or overflows the kernel's 1/(2σ²); above, no human-sized skin is resolved),
and τ ≥ σ / 100 is not required — any pair in range is a valid likelihood.
"""

from __future__ import annotations

import math

from ..errors import ArgumentError, short
from ..io._memory import available_memory

__all__ = ["SIGMA_RANGE", "TAU_RANGE", "MAX_PARTICLES", "MAX_POINTS", "run_bytes", "available_memory",
           "check_memory", "check_sigma_tau", "format_bytes"]

#: metres: the noise scale σ and the distance threshold τ of the likelihood
SIGMA_RANGE = (1e-4, 10.0)
TAU_RANGE = (1e-4, 10.0)
#: hard limits, whatever the memory: beyond them an int64 index or a float sum loses meaning
MAX_PARTICLES = 10 ** 9
MAX_POINTS = 10 ** 9

BASE = 64 * 2 ** 20          # bytes: the clip, the model, Numba's buffers (beyond the interpreter itself)
PER_PARTICLE = 32 * 2 ** 10  # bytes a particle at the peak of one step
PER_POINT = 1 * 2 ** 10      # bytes a point of the current frame (candidate lists, sensor buffers)
PER_STORED_POINT = 3 * 8 * 2  # bytes a point kept for the whole sequence (float64 xyz, and one copy)


def run_bytes(particles: int, points: int, frames: int) -> int:
    """Upper bound of one tracking run's peak memory, bytes (see the module docstring)."""
    return int(BASE + particles * PER_PARTICLE + points * PER_POINT + frames * points * PER_STORED_POINT)


def format_bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} PiB"  # pragma: no cover


def check_memory(need: int, what: str, force: bool = False, available: int | None = None) -> None:
    """:class:`ArgumentError` when ``need`` bytes exceed what the machine has (``available``, default measured).

    ``what`` says what needs it (e.g. "500 particles × 1000 points × 100 frames");
    ``force`` skips the refusal (the run may then be killed by the system).
    """
    have = available_memory() if available is None else available
    if force or have is None or need <= have:
        return
    raise ArgumentError(f"{what} needs about {format_bytes(need)} of memory, but this machine has "
                        f"{format_bytes(have)} available; use fewer particles or points, or --force to try anyway")


def check_count(value, name: str, limit: int) -> int:
    """A positive integer count (particles, points) no larger than ``limit``."""
    try:
        ok = not isinstance(value, bool) and int(value) == value and 1 <= value <= limit
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise ArgumentError(f"{name} must be an integer in [1, {limit}], got {short(value)}")
    return int(value)


def check_sigma_tau(sigma, tau) -> None:
    """σ and τ (metres) numbers within :data:`SIGMA_RANGE` and :data:`TAU_RANGE`."""
    for name, v, (lo, hi) in (("sigma", sigma, SIGMA_RANGE), ("tau", tau, TAU_RANGE)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
            raise ArgumentError(f"{name} must be a positive number of metres in [{lo:g}, {hi:g}], got {short(v)}")
