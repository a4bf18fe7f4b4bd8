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


#: file up axis -> the proper rotation (3, 3) that turns it into +Y, keeping the frame right-handed
UP_ROTATIONS = {
    "Y": np.eye(3),
    "-Y": np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]]),
    "Z": np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),     # (x, y, z) -> (x, z, -y)
    "-Z": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),    # (x, y, z) -> (x, -z, y)
    "X": np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]),     # (x, y, z) -> (-y, x, z)
    "-X": np.array([[0.0, 1, 0], [-1, 0, 0], [0, 0, 1]]),    # (x, y, z) -> (y, -x, z)
}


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
    channel_names : tuple of str — the file's channel of each DoF
    up_axis : str — the file's up axis: "Y" (the BVH convention and the
        tracker's), "Z", "X", or one of them with a "-"; see :attr:`up_rotation`
    units_confidence : float in [0, 1] — how sure the unit detection was (1.0 for a given scale)
    joint_map : dict or None — model point -> this file's joint, for names the
        tracking model's aliases do not know (see :func:`artrack.tracking_skeleton`)
    """

    skeleton: Skeleton
    theta: np.ndarray
    frame_time: float
    scale: float = 1.0
    units: str = "m"
    source: str | None = None
    channel_names: tuple = field(default=(), repr=False)
    up_axis: str = "Y"
    units_confidence: float = 1.0
    joint_map: dict | None = field(default=None, repr=False)

    def __post_init__(self):
        th = np.array(self.theta, dtype=np.float64, copy=True)
        if th.ndim != 2 or th.shape[1] != self.skeleton.n_dof:
            raise ArgumentError(f"theta must have shape (T, {self.skeleton.n_dof}), got {th.shape}")
        if not (self.frame_time > 0 and math.isfinite(self.frame_time)):
            raise ArgumentError(f"frame_time must be a positive number of seconds, got {self.frame_time}")
        th.setflags(write=False)
        object.__setattr__(self, "theta", th)
        if self.up_axis not in UP_ROTATIONS:
            raise ArgumentError(f"up_axis must be one of {sorted(UP_ROTATIONS)}, got {self.up_axis!r}")
        if self.joint_map is not None:
            if not isinstance(self.joint_map, dict) or not all(
                    isinstance(k, str) and isinstance(v, str) for k, v in self.joint_map.items()):
                raise ArgumentError(f"joint_map must map model point names to joint names (str -> str), "
                                    f"got {self.joint_map!r}")
            object.__setattr__(self, "joint_map", dict(self.joint_map))

    def __repr__(self) -> str:
        where = self.source if self.source is not None else "in memory"
        return (f"Motion({where!r}, {self.n_frames} frames at {self.frame_rate:g} Hz, "
                f"{self.skeleton.n_joints} joints, units={self.units!r}, up_axis={self.up_axis!r})")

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

    @property
    def up_rotation(self) -> np.ndarray:
        """(3, 3) the rotation taking the file's frame to one with Y up (identity for Y-up files)."""
        return UP_ROTATIONS[self.up_axis].copy()

    def upright_positions(self, backend: str = "numba") -> np.ndarray:
        """(T, J, 3) world positions turned so that up is +Y, the tracker's convention, metres."""
        pos = self.positions(backend=backend)
        if self.up_axis == "Y":
            return pos
        return pos @ UP_ROTATIONS[self.up_axis].T

    def slice(self, start: int = 0, stop: int | None = None, step: int = 1) -> Motion:
        """A motion of frames ``start:stop:step`` (frame time scaled by ``step``)."""
        th = self.theta[start:stop:step]
        if th.shape[0] == 0:
            raise ArgumentError(f"frame range {start}:{stop}:{step} selects no frame of {self.n_frames}")
        return Motion(self.skeleton, th, self.frame_time * step, self.scale, self.units, self.source,
                      self.channel_names, self.up_axis, self.units_confidence, self.joint_map)
