"""Shared learning for the two spatial priors: Σ (3L,) from recorded end-effector motion."""

from __future__ import annotations

import numpy as np

from ..io.bvh import Motion
from ..core.skeleton import Skeleton
from .learning import POSITION_FLOOR, difference_variances, end_effector_scales, recorded_end_effectors
from ..errors import ArgumentError


class SpatialLearning:
    """``from_positions`` / ``from_motion`` / ``with_scales`` for priors built as ``cls(skeleton, variances, **kw)``."""

    @classmethod
    def from_positions(cls, skeleton: Skeleton, positions, scales: dict | None = None,
                       floor: float = POSITION_FLOOR, **kwargs):
        """Variances of the frame-to-frame changes of every end-effector coordinate.

        Parameters
        ----------
        positions : (T, L, 3) recorded end-effector positions, metres (order of
            ``skeleton.end_effectors``)
        scales : ``{end-effector name: factor}`` multiplying that end-effector's standard deviation
        """
        L = skeleton.n_end_effectors
        p = np.asarray(positions, dtype=np.float64)
        if p.ndim != 3 or p.shape[1:] != (L, 3):
            raise ArgumentError(f"positions must have shape (T, {L}, 3), got {p.shape}")
        var = difference_variances(p, floor, "positions")
        return cls(skeleton, np.maximum(var * end_effector_scales(skeleton, scales) ** 2, floor), **kwargs)

    @classmethod
    def from_motion(cls, motion: Motion, model: Skeleton | None = None, scales: dict | None = None,
                    floor: float = POSITION_FLOOR, **kwargs):
        """Learn from a recording's end-effector positions; ``model`` defaults to its tracking skeleton."""
        from ..manifold.fitting import model_for

        if model is None:
            model = model_for(motion)
        return cls.from_positions(model, recorded_end_effectors(motion, model), scales=scales,
                                  floor=floor, **kwargs)

    def with_scales(self, scales: dict):
        """A copy with some end-effectors' standard deviations multiplied by factors."""
        var = np.maximum(self.variances * end_effector_scales(self.skeleton, scales) ** 2, POSITION_FLOOR)
        return self._replace(var)
