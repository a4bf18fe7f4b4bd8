"""The length unit and the up axis of a BVH file, read from the body it describes.

BVH files carry no unit and no up axis. Both are inferred here from the
skeleton itself, so that a child, a partial skeleton and a Z-up export read
as well as an adult in centimetres.

Units
-----
A body's segments keep roughly fixed proportions of its standing height H in
any unit: a thigh (hip to knee) is about 0.245 H, a shank 0.246 H, an upper arm
0.186 H, a forearm 0.146 H, the trunk (pelvis to the base of the neck) about
0.29 H and a hand 0.108 H (Drillis & Contini; Winter, *Biomechanics and Motor
Control of Human Movement*, Fig. 4.1). A child's legs are relatively shorter
and its trunk relatively longer. Each segment the file names (matched with
the tracking model's joint aliases, :func:`artrack.core.joint_map.map_joints`)
gives an estimate of log H in file units, for an adult and for a child body;
their spread says how well each body plan fits. Each candidate unit of
:data:`UNITS` then turns H into metres, and a prior over standing heights
(adults about 1.70 m, log-sd 0.06; children about 1.05 m, log-sd 0.22) scores
it. The posterior over (unit, body plan) gives the unit, its confidence (the
best unit's posterior probability) and whether the body looks like a child's.

What is measured: the frame-0 distances between the matched joints, which do
not depend on the pose for rigid segments, so the rest pose need not be a
T-pose. A skeleton with no recognisable human segment falls back on its whole
extent (a person's joints span about 0.95 H), with the confidence capped at
0.5: the file cannot tell, and ``scale=`` / ``--scale-units`` should say.

Up axis
-------
The average direction, over frames sampled through the clip, from the feet
(else the pelvis) to the head (else the neck or chest); its largest component
names the axis (``"Y"``, ``"Z"``, ``"X"``, with a ``-`` for a body upside
down). Without those joints the BVH convention, Y up, is assumed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ArgumentError

__all__ = ["UNITS", "UnitsGuess", "guess_units", "detect_up_axis", "detect_scale"]

#: metres per file unit for the units the detector considers.
UNITS = {
    "m": 1.0,
    "cm": 0.01,
    "mm": 0.001,
    "inch": 0.0254,
    "cmu": 0.0254 / 0.45,  # CMU mocap: 1 unit = 1/0.45 inch
}

#: segment -> (adult fraction of height, child fraction, log-sd of the fraction across people and rigs)
SEGMENT_RATIOS = {
    "thigh": (0.245, 0.222, 0.09),
    "shank": (0.246, 0.215, 0.09),
    "upper_arm": (0.186, 0.175, 0.12),
    "forearm": (0.146, 0.135, 0.12),
    "torso": (0.290, 0.310, 0.15),
    "hand": (0.108, 0.105, 0.15),
}
#: body plan -> (prior probability, median standing height m, log-sd of the height)
BODY_PLANS = {"adult": (0.8, 1.70, 0.06), "child": (0.2, 1.05, 0.22)}
#: a person's joints span about this fraction of the standing height (fallback without names)
EXTENT_RATIO = (0.95, 0.95, 0.25)


@dataclass(frozen=True)
class UnitsGuess:
    """What the skeleton says about its unit.

    Attributes
    ----------
    scale : float — metres per file unit
    unit : str — the name in :data:`UNITS`
    confidence : float in [0, 1] — posterior probability of that unit
    height_m : float — estimated standing height in metres under that unit
    body : str — "adult", "child" or "unknown"
    basis : tuple of str — the segments measured (or "extent")
    posterior : dict unit -> probability
    """

    scale: float
    unit: str
    confidence: float
    height_m: float
    body: str
    basis: tuple
    posterior: dict

    @property
    def can_tell(self) -> bool:
        return self.confidence >= 0.6


def _matched(names, mapping) -> dict:
    if mapping is None:
        from ..core.joint_map import map_joints
        mapping = map_joints(names)
    return mapping.joints


def _segments(names, positions, parents, mapping=None) -> dict:
    """Segment lengths (file units) measured between matched joints at one frame (J, 3)."""
    found = _matched(names, mapping)
    idx = {p: names.index(n) for p, n in found.items() if n is not None}
    P = np.asarray(positions, dtype=float)

    def dist(a, b):
        if a in idx and b in idx:
            d = float(np.linalg.norm(P[idx[a]] - P[idx[b]]))
            return d if d > 0 and math.isfinite(d) else None
        return None

    out = {}
    for seg, (a, b) in {"thigh": ("hip", "knee"), "shank": ("knee", "ankle"),
                        "upper_arm": ("shoulder", "elbow"), "forearm": ("elbow", "wrist")}.items():
        vals = [v for v in (dist("l_" + a, "l_" + b), dist("r_" + a, "r_" + b)) if v is not None]
        if vals:
            out[seg] = float(np.mean(vals))
    top = dist("pelvis", "neck")
    if top is not None:
        out["torso"] = top
    # a hand: from the wrist to its farthest descendant (a fingertip), only where fingers are present
    kids = [[] for _ in names]
    for j, p in enumerate(parents):
        if p >= 0:
            kids[p].append(j)
    hands = []
    for side in ("l_wrist", "r_wrist"):
        if side not in idx:
            continue
        stack, below = list(kids[idx[side]]), []
        while stack:
            j = stack.pop()
            below.append(j)
            stack.extend(kids[j])
        if len(below) >= 6:  # fingers, not a lone End Site
            d = np.linalg.norm(P[below] - P[idx[side]], axis=1).max()
            if d > 0 and math.isfinite(d):
                hands.append(float(d))
    if hands and "forearm" not in out:
        out["hand"] = float(np.mean(hands))
    return out


def guess_units(names, parents, positions, mapping=None) -> UnitsGuess:
    """The unit of a skeleton whose joints are at ``positions`` (J, 3) file units (one frame).

    ``mapping``: the :class:`~artrack.core.joint_map.JointMapping` of ``names``, if already made.
    """
    names = list(names)
    P = np.asarray(positions, dtype=float).reshape(-1, 3)
    with np.errstate(all="ignore"):
        segs = _segments(names, P, np.asarray(parents), mapping)
        extent = float(np.max(np.ptp(P, axis=0))) if len(P) else 0.0
    named = bool(segs)
    if named:
        measures = {k: (v, *SEGMENT_RATIOS[k]) for k, v in segs.items()}
    else:
        if not (extent > 0 and math.isfinite(extent)):
            raise ArgumentError("cannot detect units: the skeleton has zero (or non-finite) size; give scale=")
        measures = {"extent": (extent, *EXTENT_RATIO)}
    scores = {}  # (unit, plan) -> score
    heights = {}
    for plan_i, (plan, (p_plan, h_med, h_sd)) in enumerate(BODY_PLANS.items()):
        logs = np.array([math.log(v / r[plan_i]) for v, *r in ((m[0], m[1], m[2]) for m in measures.values())])
        sds = np.array([m[3] for m in measures.values()])
        w = 1.0 / sds ** 2
        log_h = float(np.sum(w * logs) / np.sum(w))
        chi2 = float(np.sum(w * (logs - log_h) ** 2))
        # the segments of one body are not independent: the estimate is no better than its best segment's half
        sd_est = max(float(1.0 / math.sqrt(np.sum(w))), 0.5 * float(sds.min()))
        total = math.hypot(h_sd, sd_est)
        for unit, s in UNITS.items():
            z = (log_h + math.log(s) - math.log(h_med)) / total
            scores[unit, plan] = p_plan * math.exp(-0.5 * chi2 - 0.5 * z * z) / total
            heights[unit, plan] = math.exp(log_h) * s
    norm = sum(scores.values())
    if not norm > 0:  # every unit is absurd for a human: keep the least absurd, with no confidence
        best = min(scores, key=lambda k: abs(math.log(heights[k] / BODY_PLANS[k[1]][1])))
        post = {u: 1.0 if u == best[0] else 0.0 for u in UNITS}
        conf = 0.0
    else:
        post = {u: sum(scores[u, p] for p in BODY_PLANS) / norm for u in UNITS}
        best_unit = max(post, key=post.get)
        best = max(((best_unit, p) for p in BODY_PLANS), key=lambda k: scores[k])
        conf = post[best_unit]
    unit, plan = best
    if not named:
        conf = min(conf, 0.5)  # not identified as a human: the extent says little
        plan = "unknown"
    return UnitsGuess(scale=UNITS[unit], unit=unit, confidence=float(conf), height_m=float(heights[best]),
                      body=plan, basis=tuple(measures), posterior=post)


_AXES = {"X": 0, "Y": 1, "Z": 2}


def detect_up_axis(names, frames_positions, mapping=None) -> tuple[str, str]:
    """``(axis, basis)``: the file's up axis from joint positions (F, J, 3) of a few frames.

    ``axis`` is one of ``"Y"``, ``"Z"``, ``"X"``, ``"-Y"``, ``"-Z"``, ``"-X"``;
    ``basis`` says what it was read from ("feet to head", ...) or "assumed".
    """
    names = list(names)
    found = {p: names.index(n) for p, n in _matched(names, mapping).items() if n is not None}
    P = np.asarray(frames_positions, dtype=float)
    if P.ndim == 2:
        P = P[None]

    def at(points):
        got = [found[p] for p in points if p in found]
        return P[:, got].mean(axis=1) if got else None

    pairs = ((("l_ankle", "r_ankle"), ("head",), "feet to head"),
             (("l_ankle", "r_ankle"), ("neck",), "feet to neck"),
             (("pelvis",), ("head",), "pelvis to head"),
             (("pelvis",), ("neck",), "pelvis to neck"),
             (("l_knee", "r_knee"), ("pelvis",), "knees to pelvis"),
             (("l_ankle", "r_ankle"), ("pelvis",), "feet to pelvis"))
    for low, high, basis in pairs:
        a, b = at(low), at(high)
        if a is None or b is None:
            continue
        with np.errstate(all="ignore"):
            v = b - a
            n = np.linalg.norm(v, axis=1, keepdims=True)
            ok = (n[:, 0] > 0) & np.all(np.isfinite(v), axis=1)
            if not np.any(ok):
                continue
            mean = np.mean(v[ok] / n[ok], axis=0)
        k = int(np.argmax(np.abs(mean)))
        if not abs(mean[k]) > 0.5:  # lying down or a confused mapping: the direction is not clear
            continue
        return ("-" if mean[k] < 0 else "") + "XYZ"[k], basis
    return "Y", "assumed (the BVH convention: no feet, pelvis or head to measure)"


def detect_scale(offsets_file_units, parents: np.ndarray, positions_file_units=None, names=None):
    """Guess the file's length unit (backward-compatible front of :func:`guess_units`).

    ``positions_file_units`` are one frame's joint positions (J, 3); without
    them the rest pose of ``offsets_file_units`` is used. Without ``names``
    the whole extent is measured. Returns ``(scale, unit_name, extent_in_file_units)``.
    """
    parents = np.asarray(parents)
    if positions_file_units is None:
        offsets = np.asarray(offsets_file_units, dtype=float)
        rest = np.zeros((len(parents), 3))
        for j in range(1, len(parents)):
            rest[j] = rest[parents[j]] + offsets[j]
        positions_file_units = rest
    P = np.asarray(positions_file_units, dtype=float).reshape(-1, 3)
    if names is None:
        names = [f"joint{j}" for j in range(len(P))]
    g = guess_units(names, parents, P)
    return g.scale, g.unit, float(np.max(np.ptp(P, axis=0)))
