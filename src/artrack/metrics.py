"""The paper's evaluation measures (Sec. 5), in metres.

* Error (Eq. 10): ``E = 1/(T L) Σ_t Σ_l ‖a_lt − a*_lt‖`` — the mean distance
  between estimated and true end-effector positions.
* Smoothness (Eq. 11): ``S = 1/((T−1) L) Σ_{t≥2} Σ_l ‖a_lt − a_l,t−1‖`` — the
  mean size of the temporal finite difference of the estimate (the first frame
  has no predecessor, so the sum has T−1 terms).

Both take positions of shape (T, L, 3). :func:`evaluate` also gives the
per-frame error curve and per-limb values for named groups of end-effectors.
"""

from __future__ import annotations

import numpy as np
from .errors import ArgumentError

__all__ = ["error", "smoothness", "error_per_frame", "evaluate"]


def _check(a: np.ndarray, name: str) -> np.ndarray:
    # one memory layout: NumPy sums in memory order, so a view with other strides
    # (e.g. positions[:, end_effectors]) would give E and S that differ in the last bits
    arr = np.ascontiguousarray(a, dtype=float)
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise ArgumentError(f"{name} must have shape (T, L, 3), got {arr.shape}")
    if arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ArgumentError(f"{name} is empty: shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ArgumentError(f"{name} contains non-finite positions")
    return arr


def error_per_frame(estimate, truth) -> np.ndarray:
    """(T,) mean end-effector distance of each frame, metres."""
    a, b = _check(estimate, "estimate"), _check(truth, "truth")
    if a.shape != b.shape:
        raise ArgumentError(f"estimate {a.shape} and truth {b.shape} must have the same shape")
    return np.linalg.norm(a - b, axis=-1).mean(axis=1)


def error(estimate, truth) -> float:
    """E of Eq. 10, metres."""
    return float(error_per_frame(estimate, truth).mean())


def smoothness(estimate) -> float:
    """S of Eq. 11, metres (0 for a single frame)."""
    a = _check(estimate, "estimate")
    if a.shape[0] < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(a, axis=0), axis=-1).mean())


def evaluate(estimate, truth, names=None, groups=None) -> dict:
    """E, S, the error curve and per-group values.

    Parameters
    ----------
    estimate, truth : (T, L, 3) metres
    names : L names of the end-effectors (needed with ``groups``)
    groups : {group: [end-effector names]}, e.g. :data:`artrack.core.humans.LIMB_GROUPS`

    Returns
    -------
    dict with ``error_m``, ``smoothness_m``, ``truth_smoothness_m`` (S of the
    truth, the motion's own speed, for scale), ``error_per_frame_m`` (T,) and,
    with groups, ``per_limb`` ``{group: {"error_m", "smoothness_m",
    "error_per_frame_m"}}``.
    """
    a, b = _check(estimate, "estimate"), _check(truth, "truth")
    curve = error_per_frame(a, b)
    out = {"error_m": float(curve.mean()), "smoothness_m": smoothness(a), "truth_smoothness_m": smoothness(b),
           "error_per_frame_m": curve}
    if groups:
        if names is None or len(names) != a.shape[1]:
            raise ArgumentError("names must give one name per end-effector to use groups")
        per = {}
        for group, members in groups.items():
            idx = [list(names).index(m) for m in members if m in names]
            if not idx:
                continue
            curve = error_per_frame(a[:, idx], b[:, idx])
            per[group] = {"error_m": float(curve.mean()), "smoothness_m": smoothness(a[:, idx]),
                          "error_per_frame_m": curve}
        out["per_limb"] = per
    return out
