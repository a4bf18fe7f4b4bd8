"""The values of a prior-library file, checked when it is read: type, finiteness and range, key by key.

A library is a JSON file a user may hand over (``--library FILE``), so every
value is checked at load, before any is used, and a bad one is a
:class:`~artrack.errors.LibraryError` naming the file and the key
(``variances.random-walk.dofs.pelvis.Tx``), with the value echoed shortened
(:func:`artrack.io._reading.shorten`). Without this a ``1e999`` trunk frame
count gave an ``OverflowError``, a noise given as a string a NumPy
``UFuncTypeError``, an empty velocity table "dofs must be distinct" deep in the
filter, and a variance of 1e300 (or ``true``) was taken as it is.

The rules (units as :mod:`.pooled` stores them: rad² a frame for angles,
statures² a frame for lengths):

* a number is a JSON integer or float, never ``true``/``false`` nor a string,
  and finite;
* a variance is in ``(0, MAX_VARIANCE]``; a velocity spread or noise in
  ``[0, MAX_VARIANCE]`` (a DoF that never moved has none); a damping in
  ``[0, 1]``; a calibration factor in ``(0, MAX_FACTOR]``;
* ``frame_time`` in ``(0, MAX_FRAME_TIME]`` seconds (``artrack learn --rate``
  takes 1 to 1000 frames a second);
* a count (``trunk.frames``, ``provenance.frames``) an integer in
  ``[0, MAX_COUNT]``;
* ``format_version`` a small integer (a 5000-digit one is refused without
  being converted).
"""

from __future__ import annotations

import math

from ...errors import LibraryError
from ...io._reading import shorten

__all__ = ["MAX_VARIANCE", "MAX_FACTOR", "MAX_FRAME_TIME", "MAX_COUNT", "LibraryChecker"]

#: the largest variance a library may hold (rad² or statures² a frame): a std of 1000 rad or statures a frame
MAX_VARIANCE = 1e6
#: the largest calibration std factor (the calibration searches 0.8 to 2)
MAX_FACTOR = 1e3
#: the longest frame time of a library, seconds (``artrack learn --rate`` is at least 1 frame a second)
MAX_FRAME_TIME = 1.0
#: the largest frame count a library records (a year of 1000 Hz capture is 3.2e10)
MAX_COUNT = 10 ** 12


def _key(name) -> str:
    """A key of the file as part of a key path in a message: as it is when short, shortened otherwise."""
    return name if isinstance(name, str) and len(name) <= 60 and name.isprintable() else shorten(name)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


class LibraryChecker:
    """Checks of one library file's values; every failure is ``LibraryError(f"{where}: {key} ...")``."""

    def __init__(self, where: str):
        self.where = where

    def fail(self, key: str, message: str):
        raise LibraryError(f"{self.where}: {key} {message}")

    def table(self, value, key: str) -> dict:
        """``value`` if it is a JSON object."""
        if not isinstance(value, dict):
            self.fail(key, f"must be an object, got {shorten(value)}")
        return value

    def number(self, value, key: str, lo: float, hi: float, *, open_lo: bool = False, what: str = "a number") -> float:
        """``value`` as a float if it is a finite number in ``[lo, hi]`` (``(lo, hi]`` with ``open_lo``)."""
        if not _is_number(value):
            self.fail(key, f"must be {what}, got {shorten(value)} ({type(value).__name__})")
        x = float(value)
        if not math.isfinite(x):
            self.fail(key, f"must be a finite number, got {shorten(value)}")
        if x < lo or x > hi or (open_lo and x == lo):
            self.fail(key, f"must be {what} in {'(' if open_lo else '['}{lo:g}, {hi:g}], got {shorten(value)}")
        return x

    def variance(self, value, key: str, *, zero: bool = False) -> float:
        return self.number(value, key, 0.0, MAX_VARIANCE, open_lo=not zero,
                           what="a variance (a number)")

    def count(self, value, key: str, lo: int = 0) -> int:
        """``value`` if it is an integer in ``[lo, MAX_COUNT]``."""
        if not isinstance(value, int) or isinstance(value, bool) or not lo <= value <= MAX_COUNT:
            self.fail(key, f"must be an integer from {lo} to {MAX_COUNT:.0e}, got {shorten(value)}")
        return value

    def names(self, value, key: str) -> list:
        """``value`` if it is a list of distinct strings."""
        if not isinstance(value, list) or not all(isinstance(n, str) for n in value):
            self.fail(key, f"must be a list of names, got {shorten(value)}")
        if len(set(value)) != len(value):
            self.fail(key, "names a DoF twice")
        return value

    def numbers(self, value, key: str, n: int, check) -> list:
        """``value`` if it is a list of ``n`` values each passing ``check(v, key[i])``."""
        if not isinstance(value, list) or len(value) != n:
            got = f"a list of {len(value)}" if isinstance(value, list) else shorten(value)
            self.fail(key, f"must be a list of {n} numbers, got {got}")
        return [check(v, f"{key}[{i}]") for i, v in enumerate(value)]

    def known(self, table: dict, key: str, names, what: str) -> None:
        """Refuse a key of ``table`` not among ``names`` (a typo, or another skeleton's name)."""
        extra = [k for k in table if k not in names]
        if extra:
            self.fail(f"{key}.{_key(extra[0])}", f"is not {what} of the library's skeleton")

    # ------------------------------------------------------------------------------------------ the parts
    def variances(self, value, dof_names, ee_names, dynamics) -> dict:
        table = self.table(value, "variances")
        for dyn in dynamics:
            key = f"variances.{dyn}"
            per = self.table(table.get(dyn), key)
            dofs = self.table(per.get("dofs"), f"{key}.dofs")
            points = self.table(per.get("points"), f"{key}.points")
            for n in dof_names:
                if n not in dofs:
                    self.fail(f"{key}.dofs", f"has no variance for {n!r}")
                self.variance(dofs[n], f"{key}.dofs.{n}")
            self.known(dofs, f"{key}.dofs", dof_names, "a DoF")
            for n in ee_names:
                if n not in points:
                    self.fail(f"{key}.points", f"has no variances for {n!r}")
                self.numbers(points[n], f"{key}.points.{n}", 3, self.variance)
            self.known(points, f"{key}.points", ee_names, "an end-effector")
        return table

    def velocity(self, value, dof_names) -> dict:
        table = self.table(value, "velocity")
        if not table:
            self.fail("velocity", "is empty: the constant-velocity model needs at least one DoF's velocity")
        self.known(table, "velocity", dof_names, "a DoF")
        for n, v in table.items():
            key = f"velocity.{n}"
            self.table(v, key)
            for part in ("damping", "spread"):
                if part not in v:
                    self.fail(key, f"has no {part!r}")
            self.number(v["damping"], f"{key}.damping", 0.0, 1.0)
            for part in ("spread", "noise", "pose_noise"):
                if part in v:
                    self.variance(v[part], f"{key}.{part}", zero=True)
        return table

    def calibration(self, value, prior_names, dynamics, point_names) -> dict:
        table = self.table(value, "calibration")
        for prior, per in table.items():
            if prior not in prior_names:
                self.fail(f"calibration.{_key(prior)}", f"is not a prior (one of {', '.join(prior_names)})")
            for dyn, cal in self.table(per, f"calibration.{prior}").items():
                key = f"calibration.{prior}.{_key(dyn)}"
                if dyn not in dynamics:
                    self.fail(key, f"is not a dynamics (one of {', '.join(dynamics)})")
                self.table(cal, key)
                self.number(cal.get("factor"), f"{key}.factor", 0.0, MAX_FACTOR, open_lo=True)
                points = self.table(cal.get("points"), f"{key}.points")
                self.known(points, f"{key}.points", point_names, "a point")
                for n, c in points.items():
                    self.number(c, f"{key}.points.{n}", 0.0, MAX_FACTOR, open_lo=True)
        return table

    def provenance(self, value) -> dict:
        table = self.table(value, "provenance")
        if not isinstance(table.get("clips", []), list):
            self.fail("provenance.clips", f"must be a list of clips, got {shorten(table.get('clips'))}")
        if "frames" in table:
            self.count(table["frames"], "provenance.frames")
        return table

    def trunk(self, value, dof_names) -> dict:
        table = self.table(value, "trunk")
        for part in ("dofs", "mean", "std"):
            if part not in table:
                self.fail("trunk", f"must be an object with 'dofs', 'mean' and 'std' (no {part!r})")
        names = self.names(table["dofs"], "trunk.dofs")
        missing = [n for n in names if n not in dof_names]
        if missing:
            self.fail("trunk.dofs", f"names DoFs the library does not have: {shorten(missing)}")
        k = len(names)
        if not isinstance(table["mean"], list) or not isinstance(table["std"], list) \
                or len(table["mean"]) != k or len(table["std"]) != k:
            lens = [len(v) if isinstance(v, list) else shorten(v) for v in (table["mean"], table["std"])]
            self.fail("trunk", f"needs one mean and one std per DoF: {k} names, means {lens[0]}, stds {lens[1]}")
        self.numbers(table["mean"], "trunk.mean", k, lambda v, key: self.number(v, key, -4 * math.pi, 4 * math.pi,
                                                                               what="an angle (radians)"))
        self.numbers(table["std"], "trunk.std", k, lambda v, key: self.number(v, key, 0.0, 4 * math.pi,
                                                                             open_lo=True, what="a positive angle"))
        if "frames" in table:
            self.count(table["frames"], "trunk.frames")
        if "std_floor" in table:
            self.number(table["std_floor"], "trunk.std_floor", 0.0, 4 * math.pi)
        return table
