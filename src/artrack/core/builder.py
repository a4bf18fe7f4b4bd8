"""Describe a body joint by joint: :class:`SkeletonBuilder` assembles a :class:`~artrack.core.skeleton.Skeleton`.

A :class:`Skeleton` is 13 parallel arrays (offsets, DoF owners, kinds, axes,
limits, bones, radii, ...). To describe a body other than the built-in human
— a hand, a quadruped, a robot arm — add its joints one at a time, each with
its parent, its offset in the parent's frame (metres), its kind and limits::

    b = SkeletonBuilder("arm")
    b.add_joint("shoulder", kind="root")
    b.add_joint("elbow", parent="shoulder", offset=(0, -0.3, 0), kind="ball", limits={"z": (-1.5, 1.5)})
    b.add_joint("wrist", parent="elbow", offset=(0, -0.25, 0), kind="hinge", axes="x", limits=(-2.6, 0.0),
                radius=0.03)
    b.add_joint("hand", parent="wrist", offset=(0, -0.08, 0), kind="fixed")
    arm = b.build()
    print(arm)          # the indented tree

Kinds (the DoFs a joint gets, named ``"<joint>.R<axis>"`` / ``"<joint>.T<axis>"``
as in the tracking model):

``"root"``   three translations (x, y, z in the world frame), then rotations about ``axes`` (default ``"yxz"``)
``"ball"``   three rotations about ``axes`` (default ``"zxy"``), in that (intrinsic, BVH) order
``"hinge"``  one rotation about ``axes`` (one letter, default ``"x"``) or about any unit ``axis`` vector
``"fixed"``  none: an end site or a rigid point

``limits`` is one ``(lower, upper)`` pair for every rotation of the joint, or
a dict from axis letter to its pair (radians); unlisted DoFs are unbounded.
``radius`` is the skin radius of the bone from the parent to this joint
(metres); by default a fraction of the bone's length from anthropometric
tables (:func:`~artrack.core.skeleton.anthropometric_radii`). Bones of zero
length get no skin. Extra bones between points that are not parent and child
(a shoulder girdle) are added with :meth:`SkeletonBuilder.add_bone`. Every
point is an end-effector (one of the priors' spatial coordinates) unless
``end_effector=False``.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SkeletonError
from .skeleton import ROTATION, TRANSLATION, Skeleton, anthropometric_radii

__all__ = ["SkeletonBuilder", "KINDS"]

#: joint kind -> (translations, default rotation axes)
KINDS = {"root": (True, "yxz"), "ball": (False, "zxy"), "hinge": (False, "x"), "fixed": (False, "")}

_UNIT = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


class SkeletonBuilder:
    """Collects joints, then :meth:`build` checks them and returns an immutable :class:`Skeleton`."""

    def __init__(self, name: str = "skeleton"):
        self.name = str(name)
        self._joints: list[dict] = []
        self._index: dict[str, int] = {}
        self._extra_bones: list[tuple[str, str, float | None]] = []

    def __len__(self) -> int:
        return len(self._joints)

    def add_joint(self, name: str, parent: str | None = None, offset=(0.0, 0.0, 0.0), kind: str = "ball", *,
                  axes: str | None = None, axis=None, limits=None, radius: float | None = None,
                  end_effector: bool = True) -> SkeletonBuilder:
        """Add one joint (see the module docstring); returns the builder, so calls can be chained."""
        where = f"skeleton {self.name!r}, joint {name!r}"
        if not isinstance(name, str) or not name:
            raise SkeletonError(f"skeleton {self.name!r}: a joint needs a non-empty name, got {name!r}")
        if name in self._index:
            raise SkeletonError(f"{where}: a joint of that name was already added")
        if kind not in KINDS:
            raise SkeletonError(f"{where}: kind must be one of {', '.join(KINDS)}, got {kind!r}")
        if parent is None:
            if self._joints:
                raise SkeletonError(f"{where}: only the first joint may have no parent (the root is "
                                    f"{self._joints[0]['name']!r})")
        elif parent not in self._index:
            raise SkeletonError(f"{where}: parent {parent!r} has not been added yet (add parents first)")
        off = np.asarray(offset, dtype=np.float64)
        if off.shape != (3,) or not np.all(np.isfinite(off)):
            raise SkeletonError(f"{where}: offset must be 3 finite numbers (metres), got {offset!r}")
        translations, default_axes = KINDS[kind]
        vectors = self._axes(where, kind, default_axes if axes is None else axes, axis)
        limit_pairs = self._limits(where, [a for a, _ in vectors], limits)
        if radius is not None and not (math.isfinite(radius) and radius >= 0):
            raise SkeletonError(f"{where}: radius must be a non-negative number of metres, got {radius!r}")
        self._index[name] = len(self._joints)
        self._joints.append(dict(name=name, parent=parent, offset=off, kind=kind, translations=translations,
                                 rotations=vectors, limits=limit_pairs, radius=radius,
                                 end_effector=bool(end_effector)))
        return self

    def add_bone(self, a: str, b: str, radius: float | None = None) -> SkeletonBuilder:
        """A skin bone between two added points that need not be parent and child."""
        for p in (a, b):
            if p not in self._index:
                raise SkeletonError(f"skeleton {self.name!r}: bone {a!r}-{b!r} names unknown point {p!r}")
        if radius is not None and not (math.isfinite(radius) and radius >= 0):
            raise SkeletonError(f"skeleton {self.name!r}: bone {a!r}-{b!r} radius must be >= 0, got {radius!r}")
        self._extra_bones.append((a, b, radius))
        return self

    def build(self) -> Skeleton:
        """The :class:`Skeleton` of the joints added so far."""
        if not self._joints:
            raise SkeletonError(f"skeleton {self.name!r}: add at least one joint before build()")
        names, parents, offsets, types = [], [], [], []
        dof_joint, dof_kind, dof_axis, dof_names, lower, upper = [], [], [], [], [], []
        for j, jt in enumerate(self._joints):
            names.append(jt["name"])
            parents.append(-1 if jt["parent"] is None else self._index[jt["parent"]])
            off = jt["offset"].copy()
            types.append(jt["kind"])
            if jt["translations"]:
                off[:] = 0.0  # the translation DoFs replace the offset (the BVH convention)
                for a in "xyz":
                    dof_joint.append(j), dof_kind.append(TRANSLATION), dof_axis.append(_UNIT[a])
                    dof_names.append(f"{jt['name']}.T{a}"), lower.append(-np.inf), upper.append(np.inf)
            offsets.append(off)
            for (label, vec), (lo, hi) in zip(jt["rotations"], jt["limits"]):
                dof_joint.append(j), dof_kind.append(ROTATION), dof_axis.append(vec)
                dof_names.append(f"{jt['name']}.R{label}"), lower.append(lo), upper.append(hi)
        offsets = np.array(offsets).reshape(-1, 3)
        rest = np.zeros_like(offsets)
        for j in range(1, len(names)):
            rest[j] = rest[parents[j]] + offsets[j]
        bones, radii = [], []
        for j in range(1, len(names)):
            if np.linalg.norm(offsets[j]) > 1e-9:
                bones.append((parents[j], j))
                radii.append(self._joints[j]["radius"])
        for a, b, r in self._extra_bones:
            bones.append((self._index[a], self._index[b]))
            radii.append(r)
        bones_arr = np.array(bones, dtype=np.int64).reshape(-1, 2)
        if bones:
            lengths = np.linalg.norm(rest[bones_arr[:, 1]] - rest[bones_arr[:, 0]], axis=1)
            default = anthropometric_radii(lengths, names, bones_arr)
            radii = [default[i] if r is None else float(r) for i, r in enumerate(radii)]
        return Skeleton(joint_names=names, parents=parents, offsets=offsets, joint_types=types,
                        dof_joint=dof_joint, dof_kind=dof_kind, dof_axis=np.array(dof_axis).reshape(-1, 3),
                        dof_names=dof_names, lower=lower, upper=upper, bones=bones_arr, radii=radii,
                        end_effectors=[j for j, jt in enumerate(self._joints) if jt["end_effector"]],
                        name=self.name)

    # ------------------------------------------------------------------ checks
    @staticmethod
    def _axes(where: str, kind: str, axes, axis) -> list[tuple[str, tuple]]:
        if axis is not None:
            if kind != "hinge":
                raise SkeletonError(f"{where}: an axis vector is for hinges; give axes letters for a {kind}")
            v = np.asarray(axis, dtype=np.float64)
            n = float(np.linalg.norm(v)) if v.shape == (3,) else 0.0
            if not (n > 0 and math.isfinite(n)):
                raise SkeletonError(f"{where}: axis must be a non-zero 3-vector, got {axis!r}")
            return [("h", tuple(v / n))]
        if not isinstance(axes, str):
            raise SkeletonError(f"{where}: axes must be a string of x/y/z letters, got {axes!r}")
        letters = axes.lower()
        if any(a not in _UNIT for a in letters) or len(set(letters)) != len(letters):
            raise SkeletonError(f"{where}: axes must be distinct letters among x, y, z, got {axes!r}")
        expected = {"ball": 3, "hinge": 1, "fixed": 0}.get(kind)
        if expected is not None and len(letters) != expected:
            raise SkeletonError(f"{where}: a {kind} joint has {expected} rotation axes, got {axes!r}")
        return [(a, _UNIT[a]) for a in letters]

    @staticmethod
    def _limits(where: str, labels: list[str], limits) -> list[tuple[float, float]]:
        if limits is None:
            return [(-np.inf, np.inf)] * len(labels)
        if isinstance(limits, dict):
            unknown = sorted(set(str(k).lower() for k in limits) - set(labels))
            if unknown:
                raise SkeletonError(f"{where}: limits for axes {unknown} the joint does not rotate about "
                                    f"(its axes: {''.join(labels) or 'none'})")
            pairs = {str(k).lower(): v for k, v in limits.items()}
            raw = [pairs.get(a, (-np.inf, np.inf)) for a in labels]
        else:
            raw = [limits] * len(labels)
        out = []
        for a, pair in zip(labels, raw):
            try:
                lo, hi = (float(x) for x in pair)
            except (TypeError, ValueError):
                raise SkeletonError(f"{where}: limits for axis {a!r} must be a (lower, upper) pair of radians, "
                                    f"got {pair!r}") from None
            if math.isnan(lo) or math.isnan(hi) or lo > hi:
                raise SkeletonError(f"{where}: limits for axis {a!r} must have lower <= upper, got {pair!r}")
            out.append((lo, hi))
        return out
