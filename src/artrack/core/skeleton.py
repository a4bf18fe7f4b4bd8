"""The kinematic skeleton: an immutable description of a tree of rigid bones.

A :class:`Skeleton` is pure data (paper Sec. 1.1): a tree of *points* (joints and
end sites), each placed by a constant offset in its parent's frame and moved by
its own degrees of freedom (DoF). Every algorithm is a function of
``(skeleton, arrays)`` (see :mod:`artrack.core.kinematics`); nothing here holds state.

Conventions
-----------
* Points are stored in topological order: ``parents[j] < j`` and the root is
  point 0 with ``parents[0] == -1``.
* The local transform of point ``j`` is ``T(offset_j + Σ_translations) · R``
  with ``R = R_1 R_2 …`` the product of its rotation DoFs in the order they are
  listed (intrinsic rotations, BVH order). Translations are applied in the
  parent's frame before the rotations, whatever their order in the DoF list —
  the BVH convention.
* A rotation DoF turns the point's frame about a unit axis of that frame; it
  moves the point's descendants, never the point itself.
* A translation DoF shifts the point along a unit axis of its parent's frame;
  where a point has translation DoFs the offset components along those axes are
  zero (the translation replaces them, as BVH position channels do).
* Units: metres and radians.

Joint types are ``"root"`` (3 translations + 3 rotations), ``"ball"`` (3
rotations), ``"hinge"`` (1 rotation about a fixed axis), ``"fixed"`` (none) and
``"free"`` (any other BVH channel set).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from ..errors import SkeletonError, short

ROTATION = 0
TRANSLATION = 1

JOINT_TYPES = ("root", "ball", "hinge", "fixed", "free")


def _frozen(a, dtype) -> np.ndarray:
    arr = np.array(a, dtype=dtype, copy=True)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False, repr=False)
class Skeleton:
    """Immutable kinematic tree.

    Attributes
    ----------
    joint_names : tuple of str, length J
        Name of every point (joints under their own names, BVH end sites as
        ``<parent>_end``).
    parents : (J,) int
        Parent point index, ``-1`` for the root.
    offsets : (J, 3) float, metres
        Offset of each point from its parent, in the parent's frame.
    joint_types : tuple of str, length J
        One of :data:`JOINT_TYPES`.
    dof_joint : (D,) int
        Point that owns each degree of freedom.
    dof_kind : (D,) int
        :data:`ROTATION` or :data:`TRANSLATION`.
    dof_axis : (D, 3) float
        Unit axis of each DoF (point's frame for rotations, parent's frame for
        translations).
    dof_names : tuple of str, length D
    lower, upper : (D,) float
        Box limits (radians or metres); ``±inf`` where unbounded.
    bones : (B, 2) int
        ``(parent_point, child_point)`` of every bone of non-zero length.
    radii : (B,) float, metres
        Skin radius of every bone.
    end_effectors : (L,) int
        Points that make up ``F(θ) ∈ R^{3L}`` (the priors' spatial coordinates).
    ground_truth : tuple of (str or None), length J, optional
        For a tracking model, the name of the recorded joint each point stands
        for (``None`` where it has no counterpart).
    """

    joint_names: tuple
    parents: np.ndarray
    offsets: np.ndarray
    joint_types: tuple
    dof_joint: np.ndarray
    dof_kind: np.ndarray
    dof_axis: np.ndarray
    dof_names: tuple
    lower: np.ndarray
    upper: np.ndarray
    bones: np.ndarray
    radii: np.ndarray
    end_effectors: np.ndarray
    ground_truth: tuple | None = None
    name: str = "skeleton"
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        J = len(self.joint_names)
        set_ = object.__setattr__
        set_(self, "joint_names", tuple(str(n) for n in self.joint_names))
        set_(self, "joint_types", tuple(self.joint_types))
        set_(self, "dof_names", tuple(self.dof_names))
        set_(self, "parents", _frozen(self.parents, np.int64))
        set_(self, "offsets", _frozen(self.offsets, np.float64).reshape(-1, 3))
        set_(self, "dof_joint", _frozen(self.dof_joint, np.int64).reshape(-1))
        set_(self, "dof_kind", _frozen(self.dof_kind, np.int64).reshape(-1))
        set_(self, "dof_axis", _frozen(self.dof_axis, np.float64).reshape(-1, 3))
        set_(self, "lower", _frozen(self.lower, np.float64).reshape(-1))
        set_(self, "upper", _frozen(self.upper, np.float64).reshape(-1))
        set_(self, "bones", _frozen(self.bones, np.int64).reshape(-1, 2))
        set_(self, "radii", _frozen(self.radii, np.float64).reshape(-1))
        set_(self, "end_effectors", _frozen(self.end_effectors, np.int64).reshape(-1))
        if self.ground_truth is not None:
            set_(self, "ground_truth", tuple(self.ground_truth))
        D = len(self.dof_names)
        problems = []
        if len(set(self.joint_names)) != J:
            problems.append("joint names are not unique")
        if self.parents.shape != (J,) or self.offsets.shape != (J, 3):
            problems.append(f"parents/offsets must have {J} rows")
        elif J == 0 or self.parents[0] != -1 or np.any(self.parents[1:] < 0) or np.any(
            self.parents[1:] >= np.arange(1, J)
        ):
            problems.append("points must be in topological order with the root first")
        if len(self.joint_types) != J or any(t not in JOINT_TYPES for t in self.joint_types):
            problems.append(f"joint_types must be {J} entries of {JOINT_TYPES}")
        for name, arr in (("dof_joint", self.dof_joint), ("dof_kind", self.dof_kind),
                          ("lower", self.lower), ("upper", self.upper)):
            if arr.shape != (D,):
                problems.append(f"{name} must have shape ({D},), got {arr.shape}")
        if self.dof_axis.shape != (D, 3):
            problems.append(f"dof_axis must have shape ({D}, 3)")
        elif D and not np.allclose(np.linalg.norm(self.dof_axis, axis=1), 1.0):
            problems.append("dof_axis rows must be unit vectors")
        if D and (np.any(self.dof_joint < 0) or np.any(self.dof_joint >= J)):
            problems.append("dof_joint out of range")
        if np.any(self.lower > self.upper):
            bad = [self.dof_names[i] for i in np.flatnonzero(self.lower > self.upper)]
            problems.append(f"lower > upper for {bad}")
        if self.radii.shape != (len(self.bones),):
            problems.append("radii must have one entry per bone")
        elif np.any(self.radii < 0):
            problems.append("radii must be non-negative")
        if np.any(self.end_effectors < 0) or np.any(self.end_effectors >= J):
            problems.append("end_effectors out of range")
        if self.ground_truth is not None and len(self.ground_truth) != J:
            problems.append("ground_truth must have one entry per point")
        if problems:
            raise SkeletonError(f"invalid skeleton {short(self.name)}: " + "; ".join(problems))
        # DoFs of one point must be contiguous so a point's transform is one block.
        if D:
            order = np.argsort(self.dof_joint, kind="stable")
            if not np.array_equal(order, np.arange(D)):
                raise SkeletonError(f"invalid skeleton {short(self.name)}: DoFs must be grouped by point in "
                                    "point order")

    # ------------------------------------------------------------- printing
    def __repr__(self) -> str:
        return (f"Skeleton({self.name!r}: {self.n_joints} points, {self.n_dof} DoF, {self.n_bones} bones, "
                f"{self.n_end_effectors} end-effectors)")

    def __str__(self) -> str:
        return self.tree()

    def tree(self) -> str:
        """The skeleton as an indented tree: each point with its kind, DoFs and offset (metres).

        One line a point, children below their parent; a DoF with finite limits
        shows them in degrees (rotations) or metres.
        """
        lines = [repr(self)]

        def dofs(j: int) -> str:
            out = []
            for d in range(self.dof_slices[j].start, self.dof_slices[j].stop):
                label = self.dof_names[d].rsplit(".", 1)[-1]
                lo, hi = self.lower[d], self.upper[d]
                if np.isfinite(lo) or np.isfinite(hi):
                    f = np.degrees if self.dof_kind[d] == ROTATION else (lambda v: v)
                    label += f"[{f(lo):.0f},{f(hi):.0f}]"
                out.append(label)
            return " ".join(out)

        def walk(j: int, prefix: str, last: bool, top: bool) -> None:
            head = "" if top else prefix + ("└─ " if last else "├─ ")
            off = self.offsets[j]
            mark = " *" if j in set(self.end_effectors.tolist()) else ""
            lines.append(f"{head}{self.joint_names[j]}{mark}  {self.joint_types[j]}  "
                         f"({off[0]:+.3f}, {off[1]:+.3f}, {off[2]:+.3f})  {dofs(j)}".rstrip())
            kids = self.children[j]
            for i, k in enumerate(kids):
                walk(k, "" if top else prefix + ("   " if last else "│  "), i == len(kids) - 1, False)

        walk(0, "", True, True)
        lines.append("(* end-effector; offsets in metres; limits in degrees or metres)")
        return "\n".join(lines)

    # ------------------------------------------------------------------ sizes
    @property
    def n_joints(self) -> int:
        """J, the number of points."""
        return len(self.joint_names)

    @property
    def n_dof(self) -> int:
        """D, the number of degrees of freedom."""
        return len(self.dof_names)

    @property
    def n_bones(self) -> int:
        return len(self.bones)

    @property
    def n_end_effectors(self) -> int:
        """L, the number of end-effectors."""
        return len(self.end_effectors)

    @property
    def end_effector_names(self) -> tuple:
        return tuple(self.joint_names[i] for i in self.end_effectors)

    # -------------------------------------------------------------- structure
    def index(self, name: str) -> int:
        """Index of the point called ``name``."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise KeyError(f"skeleton {short(self.name)} has no point named {short(name)}") from None

    def dof_index(self, name: str) -> int:
        try:
            return self.dof_names.index(name)
        except ValueError:
            raise KeyError(f"skeleton {self.name!r} has no degree of freedom named {name!r}") from None

    def joint_dofs(self, joints) -> np.ndarray:
        """Indices (in DoF order) of the degrees of freedom of the points named in ``joints``; names the
        skeleton lacks have none."""
        names = set(joints)
        return np.array([d for d, j in enumerate(self.dof_joint) if self.joint_names[j] in names], dtype=np.int64)

    @cached_property
    def children(self) -> tuple:
        """Tuple of child index tuples, one per point."""
        kids = [[] for _ in range(self.n_joints)]
        for j, p in enumerate(self.parents):
            if p >= 0:
                kids[p].append(j)
        return tuple(tuple(k) for k in kids)

    @cached_property
    def is_ancestor(self) -> np.ndarray:
        """(J, J) bool: ``is_ancestor[a, j]`` is true when ``a`` is ``j`` or above it."""
        J = self.n_joints
        anc = np.eye(J, dtype=bool)
        for j in range(1, J):
            anc[:, j] |= anc[:, self.parents[j]]
        anc.setflags(write=False)
        return anc

    @cached_property
    def dof_moves(self) -> np.ndarray:
        """(D, J) bool: whether DoF ``n`` moves point ``j``.

        A rotation moves the strict descendants of its point, a translation its
        point and all descendants.
        """
        moves = self.is_ancestor[self.dof_joint].copy()
        rot = self.dof_kind == ROTATION
        moves[np.flatnonzero(rot), self.dof_joint[rot]] = False
        moves.setflags(write=False)
        return moves

    @cached_property
    def dof_slices(self) -> tuple:
        """For each point, the ``slice`` of its DoFs in θ."""
        starts = np.searchsorted(self.dof_joint, np.arange(self.n_joints), side="left")
        stops = np.searchsorted(self.dof_joint, np.arange(self.n_joints), side="right")
        return tuple(slice(int(a), int(b)) for a, b in zip(starts, stops))

    @cached_property
    def bone_lengths(self) -> np.ndarray:
        """(B,) length of each bone at the rest pose, metres."""
        return np.linalg.norm(self.offsets[self.bones[:, 1]], axis=1)

    def chains(self) -> dict:
        """Kinematic chains from the root outward, as ``{name: [point, ...]}``.

        A chain starts at the root or a branching point and runs to a leaf; it
        is named after its leaf. Points on the shared trunk are listed in each
        chain, so every list reads pelvis → ... → extremity.
        """
        out = {}
        for leaf in range(self.n_joints):
            if self.children[leaf]:
                continue
            path = [leaf]
            while self.parents[path[-1]] >= 0:
                path.append(int(self.parents[path[-1]]))
            out[self.joint_names[leaf]] = path[::-1]
        return out

    # ------------------------------------------------------------------ poses
    def zero_pose(self) -> np.ndarray:
        """(D,) the pose with every DoF at 0 clipped into the box."""
        return np.clip(np.zeros(self.n_dof), self.lower, self.upper)

    def clip(self, theta: np.ndarray) -> np.ndarray:
        """Clamp poses into the joint limits (same shape as ``theta``)."""
        return np.clip(theta, self.lower, self.upper)

    def within_limits(self, theta: np.ndarray, atol: float = 1e-12) -> np.ndarray:
        """Boolean per pose: every DoF inside ``[lower - atol, upper + atol]``."""
        theta = np.asarray(theta)
        return np.all((theta >= self.lower - atol) & (theta <= self.upper + atol), axis=-1)

    def replace(self, **changes) -> Skeleton:
        """A copy with some fields replaced (the skeleton itself never changes)."""
        fields = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "_cache"}
        fields.update(changes)
        return Skeleton(**fields)

    def with_limits(self, lower=None, upper=None) -> Skeleton:
        return self.replace(lower=self.lower if lower is None else lower,
                            upper=self.upper if upper is None else upper)

    def with_radii(self, radii) -> Skeleton:
        return self.replace(radii=radii)

    def check_theta(self, theta, name: str = "theta") -> tuple[np.ndarray, bool]:
        """Validate a pose array; return it as (N, D) float64 and whether it was 1-D."""
        arr = np.asarray(theta, dtype=np.float64)
        single = arr.ndim == 1
        if single:
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != self.n_dof:
            raise SkeletonError(
                f"{name} must have shape (N, {self.n_dof}) or ({self.n_dof},) for skeleton "
                f"{self.name!r}, got {np.shape(theta)}")
        if not np.all(np.isfinite(arr)):
            raise SkeletonError(f"{name} contains non-finite values")
        return arr, single


def default_bones(parents: np.ndarray, offsets: np.ndarray, min_length: float = 1e-6) -> np.ndarray:
    """Bones ``(parent, child)`` for every child whose offset is longer than ``min_length``."""
    parents = np.asarray(parents)
    length = np.linalg.norm(np.asarray(offsets), axis=1)
    kids = [j for j in range(1, len(parents)) if length[j] > min_length]
    return np.array([(int(parents[j]), j) for j in kids], dtype=np.int64).reshape(-1, 2)


def anthropometric_radii(skeleton_or_lengths, joint_names=None, bones=None) -> np.ndarray:
    """Default skin radius per bone from its length, metres.

    Proportions follow common anthropometric tables (Winter, *Biomechanics and
    Motor Control of Human Movement*): a limb segment's mean radius is roughly
    a fixed fraction of its length — ~0.13 for upper arms, ~0.12 for forearms,
    ~0.16 for thighs, ~0.12 for shanks — and the trunk's about 0.35. Bones are
    classified by the names of their end points; anything unrecognised gets
    0.15 × length, bounded to [2 cm, 20 cm].
    """
    if isinstance(skeleton_or_lengths, Skeleton):
        sk = skeleton_or_lengths
        lengths, joint_names, bones = sk.bone_lengths, sk.joint_names, sk.bones
    else:
        lengths = np.asarray(skeleton_or_lengths, dtype=float)
    radii = np.empty(len(lengths))
    for b, length in enumerate(lengths):
        child = joint_names[bones[b][1]].lower() if joint_names is not None else ""
        parent = joint_names[bones[b][0]].lower() if joint_names is not None else ""
        if "neck" in child or "chest" in child or "spine" in child or "back" in child:
            frac = 0.35 if "neck" in child and "pelvis" in parent else 0.30
        elif "head" in child:
            frac = 1.0
        elif "elbow" in child or "lowerarm" in child or "upperarm" in parent:
            frac = 0.16
        elif "wrist" in child or "hand" in child:
            frac = 0.13
        elif "knee" in child or "lowerleg" in child:
            frac = 0.17
        elif "ankle" in child or "foot" in child:
            frac = 0.12
        elif "shoulder" in child or "hip" in child or "collar" in child:
            frac = 0.45
        else:
            frac = 0.15
        radii[b] = np.clip(frac * length, 0.02, 0.20)
    return radii
