"""A recorded or estimated motion: a skeleton and one pose a frame.

:class:`Motion` is what every loader returns (:func:`artrack.read_bvh`) and
what the tracker's estimate is written as (:func:`artrack.write_bvh`). It lives
in the core so that the models (the tracking skeleton, the priors' learning)
can take one without knowing which file format it came from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .skeleton import Skeleton
from ..errors import ArgumentError


@dataclass(frozen=True, eq=False)
class Motion:
    """A recorded (or estimated) motion: a skeleton and one pose a frame.

    Attributes
    ----------
    skeleton : Skeleton
    theta : (T, D) float — radians for rotations, metres for translations
    frame_time : float — seconds between frames
    scale : float — metres per unit of the source file (1.0 when not read from a file)
    units : str — name of the detected or given unit
    source : str or None — path of the file read
    """

    skeleton: Skeleton
    theta: np.ndarray
    frame_time: float
    scale: float = 1.0
    units: str = "m"
    source: str | None = None
    channel_names: tuple = field(default=(), repr=False)

    def __post_init__(self):
        th = np.array(self.theta, dtype=np.float64, copy=True)
        if th.ndim != 2 or th.shape[1] != self.skeleton.n_dof:
            raise ArgumentError(f"theta must have shape (T, {self.skeleton.n_dof}), got {th.shape}")
        if not (self.frame_time > 0 and math.isfinite(self.frame_time)):
            raise ArgumentError(f"frame_time must be a positive number of seconds, got {self.frame_time}")
        th.setflags(write=False)
        object.__setattr__(self, "theta", th)

    @property
    def joint_names(self) -> tuple:
        return self.skeleton.joint_names

    @property
    def n_frames(self) -> int:
        return self.theta.shape[0]

    @property
    def frame_rate(self) -> float:
        return 1.0 / self.frame_time

    def positions(self, backend: str = "numba") -> np.ndarray:
        """(T, J, 3) world positions of every point, metres."""
        from .kinematics import forward_kinematics
        return forward_kinematics(self.skeleton, self.theta, backend=backend)

    def slice(self, start: int = 0, stop: int | None = None, step: int = 1) -> Motion:
        """A motion of frames ``start:stop:step`` (frame time scaled by ``step``)."""
        th = self.theta[start:stop:step]
        if th.shape[0] == 0:
            raise ArgumentError(f"frame range {start}:{stop}:{step} selects no frame of {self.n_frames}")
        return Motion(self.skeleton, th, self.frame_time * step, self.scale, self.units, self.source,
                      self.channel_names)
