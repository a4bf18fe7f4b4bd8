"""The skin's head: how far it reaches beyond the recorded head point (issue 11).

A recording's head point is a joint (the top of the neck, the centre of the skull or its crown, by exporter);
the paper's skin ends its head bone there. :func:`measure_head_extension` measures, on the first cloud at the
pose a tracker starts from, how far the person's skull reaches beyond it, and :func:`skin_segments` prolongs
the head bone by that much. Units: metres.
"""

from __future__ import annotations

import numpy as np

from ..core.skeleton import Skeleton
from ..errors import ArgumentError

__all__ = ["MAX_HEAD_EXTENSION", "HEAD_QUANTILE", "HEAD_MIN_POINTS", "head_bones", "skin_segments",
           "measure_head_extension", "check_number", "check_extension"]

_EPS = 1e-12

#: the longest head extension (m) a measurement may give: a human head is under 0.3 m from chin to crown
MAX_HEAD_EXTENSION = 0.30
#: :func:`measure_head_extension`'s quantile of the heights of the points above the head point (the top of a
#: noisy skull: not the maximum, which one outlier sets) and the fewest points it needs
HEAD_QUANTILE = 0.95
HEAD_MIN_POINTS = 8


def head_bones(skeleton: Skeleton) -> np.ndarray:
    """Indices of the bones that end at a leaf point named like a head (``"head"`` in its name)."""
    names = [n.lower() for n in skeleton.joint_names]
    return np.array([b for b, (_, j) in enumerate(skeleton.bones)
                     if "head" in names[j] and not skeleton.children[j]], dtype=np.int64)


def check_number(value, name: str, unit: str, upper: float = np.inf) -> float:
    """``value`` as a float in [0, ``upper``], or a TypeError (not a number) / ArgumentError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"{name} must be a number ({unit}), got {type(value).__name__}")
    if not (np.isfinite(value) and 0 <= value <= upper):
        bound = "a finite number >= 0" if upper == np.inf else f"in [0, {upper}]"
        raise ArgumentError(f"{name} must be {bound} ({unit}), got {value}")
    return float(value)


def check_extension(head_extension):
    return check_number(head_extension, "head_extension", "m", MAX_HEAD_EXTENSION)


def skin_segments(skeleton: Skeleton, positions, head_extension: float = 0.0):
    """Bone starts and ends (N, B, 3) of the skin from point positions (N, J, 3): the bones, with every head
    bone (:func:`head_bones`) prolonged by ``head_extension`` m beyond its end, along the bone."""
    pos = np.asarray(positions, dtype=np.float64)
    if pos.ndim == 2:
        pos = pos[None]
    J = skeleton.n_joints
    if pos.ndim != 3 or pos.shape[1:] != (J, 3):
        raise ArgumentError(f"positions must have shape (N, {J}, 3), got {np.shape(positions)}")
    bones = skeleton.bones
    # np.take: the same values as pos[:, bones[:, 0]], faster and C-contiguous (the kernel's layout: no copy there)
    a, e = np.take(pos, bones[:, 0], axis=1), np.take(pos, bones[:, 1], axis=1)
    ext = check_extension(head_extension)
    hb = head_bones(skeleton) if ext > 0 else ()  # the paper's skin (0) on the filter's hot path: no search
    if len(hb):
        d = e[:, hb] - a[:, hb]
        n = np.linalg.norm(d, axis=-1, keepdims=True)
        e = e.copy()
        e[:, hb] += np.where(n > _EPS, d / np.where(n > _EPS, n, 1.0), 0.0) * ext
    return a, e


def measure_head_extension(skeleton: Skeleton, positions, points, quantile: float = HEAD_QUANTILE,
                           min_points: int = HEAD_MIN_POINTS) -> float | None:
    """How far (m) the person's head reaches beyond the head point, from a cloud at a known pose.

    ``positions`` (J, 3) is the pose (the first frame's, which a tracker is given), ``points`` (K, 3) the
    cloud of that frame. The points within twice the head bone's radius of its axis line and beyond the
    head point are the skull above it; the extension is the ``quantile`` of their distances beyond the head
    point along the bone (depth noise moves a point along its ray, across the axis of an upright head, so the
    heights are nearly noise-free), capped at :data:`MAX_HEAD_EXTENSION`. None when the skeleton has no head
    bone or fewer than ``min_points`` such points are seen (a head out of view, a sparse cloud): the caller
    keeps the joint's skin (0).
    """
    hb = head_bones(skeleton)
    if hb.size == 0:
        return None
    pos = np.asarray(positions, dtype=np.float64)
    if pos.shape != (skeleton.n_joints, 3):
        raise ArgumentError(f"positions must have shape ({skeleton.n_joints}, 3), got {pos.shape}")
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    P = P[np.all(np.isfinite(P), axis=1)]
    found = []
    for b in hb:
        i, j = skeleton.bones[b]
        d = pos[j] - pos[i]
        n = np.linalg.norm(d)
        if n < _EPS:
            continue
        u = d / n
        rel = P - pos[j]
        s = rel @ u
        rho = np.linalg.norm(rel - s[:, None] * u, axis=1)
        above = s[(s > 0) & (rho <= 2.0 * skeleton.radii[b]) & (s <= MAX_HEAD_EXTENSION)]
        if above.size >= min_points:
            found.append(float(np.quantile(above, quantile)))
    return min(max(found), MAX_HEAD_EXTENSION) if found else None
