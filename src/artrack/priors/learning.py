"""Learning the priors' diagonal variances from ground truth (paper Sec. 5).

The angular prior's Σ_θ is the variance of the frame-to-frame changes of the
tracking skeleton's fitted angles (:func:`artrack.manifold.fitting.fit_angles`); the two
spatial priors' Σ (3L,) is the variance of the frame-to-frame changes of every
end-effector coordinate of the recording. A small floor keeps every variance
positive (a DoF that never moved in the clip must still be able to).

Motion-specific knowledge (paper Sec. 6) enters as scale factors on the
standard deviations: ``{"l_ankle": 0.1, "r_ankle": 0.1}`` for a person who
stands in place. For the spatial priors the keys are end-effector names; for
the angular prior they are DoF names (``"l_knee.Rx"``) or point names, which
scale all DoFs of that point.
"""

from __future__ import annotations

import numpy as np

from ..core.humans import ground_truth_positions
from ..io.bvh import Motion
from ..core.skeleton import Skeleton
from ..errors import ArgumentError

__all__ = ["ANGLE_FLOOR", "POSITION_FLOOR", "difference_variances", "end_effector_scales", "dof_scales",
           "recorded_end_effectors", "parse_scales"]

#: variance floors: (0.1 mrad)² for angles (rad²), (0.1 mm)² for coordinates (m²)
ANGLE_FLOOR = 1e-8
POSITION_FLOOR = 1e-8


def difference_variances(values, floor: float, name: str = "values") -> np.ndarray:
    """Variance over time of frame-to-frame differences: (T, ...) -> (...) flattened, floored."""
    a = np.asarray(values, dtype=np.float64)
    if a.ndim < 2 or a.shape[0] < 2:
        raise ArgumentError(f"{name} must have shape (T, ...) with T >= 2 frames, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ArgumentError(f"{name} contains non-finite values")
    if not floor > 0:
        raise ArgumentError(f"floor must be positive, got {floor}")
    d = np.diff(a.reshape(a.shape[0], -1), axis=0)
    return np.maximum(d.var(axis=0), floor)


def _check_factor(key, value) -> float:
    f = float(value)
    if not np.isfinite(f) or f < 0:
        raise ArgumentError(f"scale factor for {key!r} must be a finite number >= 0, got {value!r}")
    return f


def end_effector_scales(skeleton: Skeleton, scales: dict | None) -> np.ndarray:
    """(3L,) std factors per end-effector coordinate from ``{end-effector name: factor}``."""
    out = np.ones(3 * skeleton.n_end_effectors)
    names = skeleton.end_effector_names
    for key, value in (scales or {}).items():
        if key not in names:
            raise ArgumentError(f"scales: {key!r} is not an end-effector of {skeleton.name!r}; "
                             f"choose from {list(names)}")
        i = names.index(key)
        out[3 * i:3 * i + 3] = _check_factor(key, value)
    return out


def dof_scales(skeleton: Skeleton, scales: dict | None) -> np.ndarray:
    """(D,) std factors per DoF from ``{DoF name or point name: factor}``."""
    out = np.ones(skeleton.n_dof)
    for key, value in (scales or {}).items():
        f = _check_factor(key, value)
        if key in skeleton.dof_names:
            out[skeleton.dof_names.index(key)] = f
        elif key in skeleton.joint_names:
            sl = skeleton.dof_slices[skeleton.index(key)]
            if sl.start == sl.stop:
                raise ArgumentError(f"scales: point {key!r} has no degrees of freedom")
            out[sl] = f
        else:
            raise ArgumentError(f"scales: {key!r} is neither a DoF nor a point of {skeleton.name!r}")
    return out


def recorded_end_effectors(motion: Motion, model: Skeleton) -> np.ndarray:
    """Recorded positions of the model's end-effectors, (T, L, 3) metres."""
    return ground_truth_positions(motion, model)[:, model.end_effectors]


def parse_scales(items) -> dict:
    """``["l_ankle=0.1,r_ankle=0.1", "head=0.5"]`` (command-line form) -> ``{"l_ankle": 0.1, ...}``.

    Each item holds one or more comma-separated ``NAME=FACTOR`` pairs.
    """
    out = {}
    for item in (part.strip() for entry in (items or ()) for part in str(entry).split(",")):
        if not item:
            continue
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ArgumentError(f"scale {item!r} must read NAME=FACTOR, e.g. l_ankle=0.1")
        try:
            out[name.strip()] = _check_factor(name.strip(), value)
        except ValueError:
            raise ArgumentError(f"scale {item!r}: FACTOR must be a finite number >= 0") from None
    return out
