"""Human models: the paper's tracking skeleton, a built-in default human and motion.

The tracking skeleton follows the paper (Sec. 1.1, 5): a root at the pelvis
carrying the global position and orientation, ball joints everywhere except
the elbows and knees, which are hinges. Fingers, toes, helper joints and short
spine segments of a recording are dropped or merged: the spine becomes one bone
from the pelvis to the base of the neck.

Points of the model (J = 16) and their degrees of freedom (D = 28)::

    pelvis      root: x, y, z translation; yaw (Y), pitch (X), roll (Z)
    spine       helper at the pelvis (zero offset): torso ball X, Z, Y
    neck        base of the neck: neck ball X, Z, Y (moves the head)
    head        head joint (leaf)
    l_shoulder  fixed to the torso frame: shoulder ball Z, X, Y
    l_elbow     hinge about the upper arm's X axis (flexion is negative)
    l_wrist     leaf
    r_shoulder, r_elbow, r_wrist
    l_hip       fixed to the pelvis: hip ball Z, X, Y
    l_knee      hinge about the thigh's X axis (flexion is positive)
    l_ankle     leaf
    r_hip, r_knee, r_ankle

The rest pose (θ = 0) stands upright facing +Z with Y up, the arms hanging
down; the person's left is +X. The end-effectors (L = 15) are every point but
the zero-length ``spine`` helper. The skin has 14 bones: the torso, the
neck-head bone, two clavicles (neck -> shoulder), the pelvis -> hip bones and
the four limbs' two segments each.
"""

from __future__ import annotations

import re

import numpy as np

from ..errors import SkeletonError, short
from .joint_map import JointMapping, aliases, map_joints, match_joint
from .motion import Motion
from .skeleton import ROTATION, TRANSLATION, Skeleton

__all__ = [
    "MODEL_POINTS",
    "tracking_skeleton",
    "default_human",
    "default_motion",
    "ground_truth_positions",
    "find_joint",
    "match_joint",
    "map_joints",
    "JointMapping",
    "LIMB_GROUPS",
    "human_model",
    "skin_radii",
    "BUILTIN_LENGTHS",
    "BUILTIN_STATURE",
]

#: (name, parent, joint type, rotation axes in order)
MODEL_POINTS = (
    ("pelvis", None, "root", "YXZ"),
    ("spine", "pelvis", "ball", "XZY"),
    ("neck", "spine", "ball", "XZY"),
    ("head", "neck", "fixed", ""),
    ("l_shoulder", "spine", "ball", "ZXY"),
    ("l_elbow", "l_shoulder", "hinge", "X"),
    ("l_wrist", "l_elbow", "fixed", ""),
    ("r_shoulder", "spine", "ball", "ZXY"),
    ("r_elbow", "r_shoulder", "hinge", "X"),
    ("r_wrist", "r_elbow", "fixed", ""),
    ("l_hip", "pelvis", "ball", "ZXY"),
    ("l_knee", "l_hip", "hinge", "X"),
    ("l_ankle", "l_knee", "fixed", ""),
    ("r_hip", "pelvis", "ball", "ZXY"),
    ("r_knee", "r_hip", "hinge", "X"),
    ("r_ankle", "r_knee", "fixed", ""),
)

#: skin bones (from, to, radius as a fraction of the bone's length, bounds in metres)
SKIN_BONES = (
    ("pelvis", "neck", 0.30, (0.10, 0.20)),
    ("neck", "head", 0.80, (0.07, 0.12)),
    ("neck", "l_shoulder", 0.30, (0.04, 0.08)),
    ("neck", "r_shoulder", 0.30, (0.04, 0.08)),
    ("l_shoulder", "l_elbow", 0.15, (0.035, 0.07)),
    ("l_elbow", "l_wrist", 0.13, (0.025, 0.05)),
    ("r_shoulder", "r_elbow", 0.15, (0.035, 0.07)),
    ("r_elbow", "r_wrist", 0.13, (0.025, 0.05)),
    ("pelvis", "l_hip", 0.80, (0.06, 0.11)),
    ("pelvis", "r_hip", 0.80, (0.06, 0.11)),
    ("l_hip", "l_knee", 0.16, (0.05, 0.09)),
    ("l_knee", "l_ankle", 0.12, (0.035, 0.065)),
    ("r_hip", "r_knee", 0.16, (0.05, 0.09)),
    ("r_knee", "r_ankle", 0.12, (0.035, 0.065)),
)

#: end-effector groups for per-limb metrics, from the pelvis outward
LIMB_GROUPS = {
    "torso": ("pelvis", "neck", "head"),
    "left_arm": ("l_shoulder", "l_elbow", "l_wrist"),
    "right_arm": ("r_shoulder", "r_elbow", "r_wrist"),
    "left_leg": ("l_hip", "l_knee", "l_ankle"),
    "right_leg": ("r_hip", "r_knee", "r_ankle"),
}

_D = np.deg2rad
#: anatomical box limits (radians) per model point's rotation axes, left side;
#: the right side mirrors Z and Y rotations. Chosen generously enough that the
#: shared recordings fit (see ``fit_angles``' residual) yet exclude reversed
#: knees and elbows. Elbows and knees stop at straight (0): allowing
#: hyperextension makes (twist, bend) and (twist + π, −bend) both reachable,
#: and fitted shoulder twists then flip by π as an arm passes through straight.
_LIMITS = {
    "pelvis": {"Y": (-np.inf, np.inf), "X": (_D(-90), _D(90)), "Z": (_D(-90), _D(90))},
    "spine": {"X": (_D(-40), _D(90)), "Z": (_D(-45), _D(45)), "Y": (_D(-60), _D(60))},
    "neck": {"X": (_D(-60), _D(80)), "Z": (_D(-50), _D(50)), "Y": (_D(-80), _D(80))},
    "l_shoulder": {"Z": (_D(-40), _D(180)), "X": (_D(-180), _D(70)), "Y": (_D(-120), _D(120))},
    "l_elbow": {"X": (_D(-160), _D(0))},
    "l_hip": {"Z": (_D(-40), _D(90)), "X": (_D(-130), _D(40)), "Y": (_D(-70), _D(70))},
    "l_knee": {"X": (_D(0), _D(160))},
}

_AXIS = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}

def _aliases(point: str) -> list:
    return aliases("pelvis" if point == "spine" else point)


def find_joint(skeleton: Skeleton, point: str) -> str:
    """Name of the recorded joint of ``skeleton`` that stands for model point ``point``."""
    found = match_joint(skeleton.joint_names, point)
    if found is not None:
        return found
    raise SkeletonError(f"cannot find a joint for the model's {short(point)} in skeleton {short(skeleton.name)}; "
                        f"tried names {_aliases(point)} among {short(list(skeleton.joint_names), 2000)}")


def _build(lengths: dict, shoulder_offset, hip_offset, name: str, ground_truth=None,
           radius_scale: float = 1.0) -> Skeleton:
    """Assemble the model from segment lengths and the two rigid girdle offsets (left side, metres).

    The skin radii are fractions of the bones' lengths, clipped to bounds in
    metres (:data:`SKIN_BONES`) that ``radius_scale`` multiplies (a child's
    limbs are thinner than any adult's bound).
    """
    index = {p[0]: i for i, p in enumerate(MODEL_POINTS)}
    sx, sy, sz = shoulder_offset
    hx, hy, hz = hip_offset
    offsets = {
        "pelvis": (0.0, 0.0, 0.0),
        "spine": (0.0, 0.0, 0.0),
        "neck": (0.0, lengths["torso"], 0.0),
        "head": (0.0, lengths["head"], 0.0),
        "l_shoulder": (abs(sx), sy, sz), "r_shoulder": (-abs(sx), sy, sz),
        "l_elbow": (0.0, -lengths["upper_arm"], 0.0), "r_elbow": (0.0, -lengths["upper_arm"], 0.0),
        "l_wrist": (0.0, -lengths["forearm"], 0.0), "r_wrist": (0.0, -lengths["forearm"], 0.0),
        "l_hip": (abs(hx), hy, hz), "r_hip": (-abs(hx), hy, hz),
        "l_knee": (0.0, -lengths["thigh"], 0.0), "r_knee": (0.0, -lengths["thigh"], 0.0),
        "l_ankle": (0.0, -lengths["shank"], 0.0), "r_ankle": (0.0, -lengths["shank"], 0.0),
    }
    names, parents, offs, types = [], [], [], []
    dof_joint, dof_kind, dof_axis, dof_names, lower, upper = [], [], [], [], [], []
    for j, (pname, parent, jtype, axes) in enumerate(MODEL_POINTS):
        names.append(pname)
        parents.append(-1 if parent is None else index[parent])
        offs.append(offsets[pname])
        types.append(jtype)
        if jtype == "root":
            for ax in "XYZ":
                dof_joint.append(j)
                dof_kind.append(TRANSLATION)
                dof_axis.append(_AXIS[ax])
                dof_names.append(f"{pname}.T{ax.lower()}")
                lower.append(-np.inf)
                upper.append(np.inf)
        side_key = "l_" + pname[2:] if pname.startswith("r_") else pname
        for ax in axes:
            lo, hi = _LIMITS[side_key][ax]
            if pname.startswith("r_") and ax in "ZY":
                lo, hi = -hi, -lo  # mirror through the sagittal plane
            dof_joint.append(j)
            dof_kind.append(ROTATION)
            dof_axis.append(_AXIS[ax])
            dof_names.append(f"{pname}.R{ax.lower()}")
            lower.append(lo)
            upper.append(hi)
    bones = np.array([(index[a], index[b]) for a, b, _, _ in SKIN_BONES])
    offs = np.array(offs)
    # clavicle and pelvis bones are not parent->child in the tree: measure them at rest
    rest = np.zeros((len(names), 3))
    for j in range(1, len(names)):
        rest[j] = rest[parents[j]] + offs[j]
    length = np.linalg.norm(rest[bones[:, 1]] - rest[bones[:, 0]], axis=1)
    radii = skin_radii(length, radius_scale)
    end_effectors = [i for i, n in enumerate(names) if n != "spine"]
    return Skeleton(
        joint_names=names, parents=parents, offsets=offs, joint_types=types,
        dof_joint=dof_joint, dof_kind=dof_kind, dof_axis=dof_axis, dof_names=dof_names,
        lower=lower, upper=upper, bones=bones, radii=radii, end_effectors=end_effectors,
        ground_truth=ground_truth, name=name)


#: the built-in adult's stature, metres (:func:`default_human`)
BUILTIN_STATURE = 1.75
#: the built-in adult's segment lengths and girdle offsets (left side), metres, for :data:`BUILTIN_STATURE`
BUILTIN_LENGTHS = dict(torso=0.50, head=0.16, upper_arm=0.29, forearm=0.26, thigh=0.43, shank=0.42)
BUILTIN_SHOULDER = (0.18, 0.44, -0.01)
BUILTIN_HIP = (0.09, -0.06, 0.0)


def skin_radii(bone_lengths, radius_scale: float = 1.0) -> np.ndarray:
    """(B,) skin radii of the :data:`SKIN_BONES` of these lengths (m): a fraction of each, clipped to its
    bounds × ``radius_scale``."""
    return np.array([np.clip(frac * L, lo * radius_scale, hi * radius_scale)
                     for (_, _, frac, (lo, hi)), L in zip(SKIN_BONES, bone_lengths)])


def human_model(lengths: dict, shoulder_offset, hip_offset, *, name: str = "human",
                radius_scale: float = 1.0) -> Skeleton:
    """A tracking model of the paper's topology from its segment lengths and girdle offsets (metres).

    ``lengths``: torso, head, upper_arm, forearm, thigh, shank; ``shoulder_offset``
    and ``hip_offset``: the left shoulder in the torso frame and the left hip in
    the pelvis frame (the right side mirrors them); ``radius_scale`` scales the
    skin radii's bounds (see :func:`skin_radii`).
    """
    return _build(dict(lengths), shoulder_offset, hip_offset, name, radius_scale=radius_scale)


def default_human() -> Skeleton:
    """A built-in adult (1.75 m) with the tracking model's topology, for work without any file."""
    return _build(BUILTIN_LENGTHS, shoulder_offset=BUILTIN_SHOULDER, hip_offset=BUILTIN_HIP,
                  name="default_human")


def _frame(lateral: np.ndarray, up: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations whose columns are (left, up, forward) from lateral and up vectors."""
    u = up / np.linalg.norm(up, axis=-1, keepdims=True)
    l = lateral - np.sum(lateral * u, axis=-1, keepdims=True) * u
    l /= np.linalg.norm(l, axis=-1, keepdims=True)
    f = np.cross(l, u)
    return np.stack([l, u, f], axis=-1)


def _synthesised_fraction(P: dict, pos, skel: Skeleton, bone) -> float:
    """Where on the bone (from, to) a missing neck sits: level with the shoulders, in [0.2, 0.9]."""
    a, b = (pos[:, skel.index(n)] for n in bone)
    d = b - a
    if "l_shoulder" in P and "r_shoulder" in P:
        mid = 0.5 * (P["l_shoulder"] + P["r_shoulder"])
        with np.errstate(all="ignore"):
            t = np.sum((mid - a) * d, axis=-1) / np.sum(d * d, axis=-1)
        t = t[np.isfinite(t)]
        if len(t):
            return float(np.clip(np.median(t), 0.2, 0.9))
    return 0.5


def _synthesised_head(P: dict, pos, skel: Skeleton, bone) -> float:
    """Where along the bone (a, b) a missing head sits, as ``lerp(a, b, t)``'s t: beyond the neck along the
    bone's direction by the built-in human's head segment in proportion to the torso (pelvis to neck)."""
    a, b = (pos[:, skel.index(n)] for n in bone)
    ab = float(np.median(np.linalg.norm(b - a, axis=-1)))
    torso = float(np.median(np.linalg.norm(P["neck"] - P["pelvis"], axis=-1)))
    if not (ab > 1e-6 and torso > 1e-6):
        raise SkeletonError(f"the recording's neck bone {short(bone[0])} -> {short(bone[1])} has zero length; "
                            "cannot synthesise a head along it")
    to_neck = float(np.median(np.linalg.norm(P["neck"] - a, axis=-1)))  # 0 when the bone starts at the neck
    return (to_neck + torso * BUILTIN_LENGTHS["head"] / BUILTIN_LENGTHS["torso"]) / ab


_LERP = re.compile(r"^lerp\((.+),(.+),([-+0-9.eE]+)\)$")


def _recorded_point(motion: Motion, entry: str, pos: np.ndarray) -> np.ndarray:
    """(T, 3) the recorded point a ``ground_truth`` entry names: a joint, or ``lerp(a,b,t)`` on a bone."""
    names = motion.joint_names
    if entry in names:
        return pos[:, names.index(entry)]
    m = _LERP.match(entry)
    if m and m.group(1) in names and m.group(2) in names:
        t = float(m.group(3))
        a, b = pos[:, names.index(m.group(1))], pos[:, names.index(m.group(2))]
        return a + t * (b - a)
    raise SkeletonError(f"the motion's skeleton {short(motion.skeleton.name)} lacks joint {short(entry)}")


def tracking_skeleton(full: Skeleton | Motion, motion: Motion | None = None, *,
                      joint_map: dict | None = None) -> Skeleton:
    """The paper's tracking model fitted to a recording's skeleton.

    Parameters
    ----------
    full : the full skeleton of a file, or the :class:`Motion` read from it.
    motion : the recording, when ``full`` is a skeleton (needed to measure the
        model's bone lengths and the girdles' shape, since BVH offsets alone
        may not describe the rest pose).
    joint_map : ``{model point: joint name}`` for joints the aliases do not
        recognise (default: the motion's own ``joint_map``, if any); it wins
        over the aliases (see :mod:`artrack.core.joint_map`).

    The recording's joints are matched with :func:`map_joints`; a missing
    neck is synthesised on the bone into the head, level with the shoulders,
    and a missing head (a chain that ends at the neck) along the neck's
    direction (its End Site, else the bone into it), beyond the neck by the
    built-in human's head segment in proportion to the torso (0.16 / 0.50).
    Positions are measured with the file's up axis turned to +Y
    (:meth:`Motion.upright_positions`), so Z-up files give the same Y-up
    model. Segment lengths are the median distances between the recorded
    joints over all frames (constant for rigid bones); the shoulders' and
    hips' offsets are the medians of their positions in the torso and pelvis
    frames, made left-right symmetric. ``ground_truth`` names, for each model
    point, the recorded joint it stands for, or ``lerp(a,b,t)`` for a point
    synthesised at fraction t of the bone a -> b (see
    :func:`ground_truth_positions`).
    """
    if isinstance(full, Motion):
        motion, skel = full, full.skeleton
    else:
        skel = full
        if not isinstance(skel, Skeleton):
            raise TypeError(f"tracking_skeleton takes a Motion or a Skeleton, got {type(full).__name__}")
        if motion is None:
            raise SkeletonError("tracking_skeleton needs the recorded motion to measure the model's bones")
    if joint_map is None:
        joint_map = motion.joint_map
    mapping = map_joints(skel.joint_names, joint_map, parents=skel.parents)
    if not mapping.complete:
        raise mapping.error(skel.name)
    pos = motion.upright_positions()
    P = {k: pos[:, skel.index(v)] for k, v in mapping.joints.items() if v is not None}
    names = dict(mapping.joints)
    if "neck" in mapping.synthesised:
        bone = mapping.synthesised["neck"]
        t = _synthesised_fraction(P, pos, skel, bone)
        names["neck"] = f"lerp({bone[0]},{bone[1]},{t:.6f})"
        P["neck"] = _recorded_point(motion, names["neck"], pos)
    if "head" in mapping.synthesised:  # a chain that ends at the neck: a head along the neck's direction
        bone = mapping.synthesised["head"]
        t = _synthesised_head(P, pos, skel, bone)
        names["head"] = f"lerp({bone[0]},{bone[1]},{t:.6f})"
        P["head"] = _recorded_point(motion, names["head"], pos)
    names["spine"] = names["pelvis"]
    P["spine"] = P["pelvis"]

    def seg(a, b):
        return float(np.median(np.linalg.norm(P[a] - P[b], axis=-1)))

    def both(a, b):
        return 0.5 * (seg("l_" + a, "l_" + b) + seg("r_" + a, "r_" + b))

    lengths = dict(torso=seg("pelvis", "neck"), head=seg("neck", "head"),
                   upper_arm=both("shoulder", "elbow"), forearm=both("elbow", "wrist"),
                   thigh=both("hip", "knee"), shank=both("knee", "ankle"))
    for k, v in lengths.items():
        if not v > 1e-3:
            raise SkeletonError(f"the recording's {k} segment has zero length; cannot build a tracking model "
                                f"(mapping: {names})")
    up = P["neck"] - P["pelvis"]
    torso = _frame(P["l_shoulder"] - P["r_shoulder"], up)
    pelvis = _frame(P["l_hip"] - P["r_hip"], up)

    def local(frames, point, origin):
        return np.median(np.einsum("tji,tj->ti", frames, P[point] - P[origin]), axis=0)

    sl, sr = local(torso, "l_shoulder", "pelvis"), local(torso, "r_shoulder", "pelvis")
    hl, hr = local(pelvis, "l_hip", "pelvis"), local(pelvis, "r_hip", "pelvis")
    shoulder = (0.5 * (sl[0] - sr[0]), 0.5 * (sl[1] + sr[1]), 0.5 * (sl[2] + sr[2]))
    hip = (0.5 * (hl[0] - hr[0]), 0.5 * (hl[1] + hr[1]), 0.5 * (hl[2] + hr[2]))
    gt = tuple(names[p[0]] for p in MODEL_POINTS)
    return _build(lengths, shoulder, hip, name=f"tracking({skel.name})", ground_truth=gt)


def ground_truth_positions(motion: Motion, model: Skeleton) -> np.ndarray:
    """Recorded positions of the model's points, (T, J_model, 3) metres, up along +Y.

    Uses ``model.ground_truth`` (the recorded joint of each point, or a
    ``lerp(a,b,t)`` point on a bone). Positions are turned by the motion's
    :attr:`~Motion.up_rotation`, as the model was built. Take
    ``[:, model.end_effectors]`` for the end-effectors.
    """
    if not isinstance(motion, Motion):
        raise TypeError(f"motion must be a Motion, got {type(motion).__name__}")
    if not isinstance(model, Skeleton):
        raise TypeError(f"model must be a Skeleton, got {type(model).__name__}")
    if model.ground_truth is None:
        raise SkeletonError(f"model {short(model.name)} has no ground-truth map (build it with tracking_skeleton)")
    names = set(motion.joint_names)
    missing = [g for g in model.ground_truth
               if g not in names and not ((m := _LERP.match(g)) and m.group(1) in names and m.group(2) in names)]
    if missing:
        raise SkeletonError(f"the motion's skeleton {short(motion.skeleton.name)} lacks joints {short(missing, 1000)}")
    pos = motion.upright_positions()
    if all(g in names for g in model.ground_truth):
        return pos[:, [motion.skeleton.index(g) for g in model.ground_truth]]
    return np.stack([_recorded_point(motion, g, pos) for g in model.ground_truth], axis=1)


def default_motion(n_frames: int = 150, frame_rate: float = 30.0) -> Motion:
    """The embedded default: the built-in human standing in place and waving both arms.

    A smooth, deterministic motion (sums of sinusoids on the shoulders,
    elbows, torso and neck, a slight sway of the pelvis), inside the joint
    limits, ``n_frames`` long at ``frame_rate`` Hz. Its ground truth is itself:
    ``ground_truth`` of the returned skeleton names its own points.
    """
    if n_frames < 2:
        raise SkeletonError(f"n_frames must be at least 2, got {n_frames}")
    sk = default_human()
    sk = sk.replace(ground_truth=sk.joint_names)
    t = np.arange(n_frames) / frame_rate
    theta = np.zeros((n_frames, sk.n_dof))

    def put(name, values):
        theta[:, sk.dof_index(name)] = values

    w = 2 * np.pi * 0.5  # a wave every two seconds
    put("pelvis.Tx", 0.02 * np.sin(0.3 * w * t))
    put("pelvis.Ty", 0.95 + 0.01 * np.sin(w * t))
    put("pelvis.Tz", 0.01 * np.sin(0.2 * w * t))
    put("pelvis.Ry", 0.15 * np.sin(0.25 * w * t))
    put("spine.Rx", 0.05 + 0.05 * np.sin(0.5 * w * t))
    put("spine.Rz", 0.04 * np.sin(0.5 * w * t + 1.0))
    put("neck.Ry", 0.3 * np.sin(0.4 * w * t))
    put("neck.Rx", 0.1 + 0.05 * np.sin(0.7 * w * t))
    ramp = np.clip(t / 1.0, 0, 1)  # raise the arms during the first second
    put("l_shoulder.Rz", ramp * (1.9 + 0.5 * np.sin(w * t)))
    put("r_shoulder.Rz", -ramp * (1.9 + 0.5 * np.sin(w * t + 0.8)))
    put("l_shoulder.Rx", -0.3 * ramp)
    put("r_shoulder.Rx", -0.3 * ramp)
    put("l_shoulder.Ry", 0.6 * ramp)
    put("r_shoulder.Ry", -0.6 * ramp)
    put("l_elbow.Rx", -ramp * (0.9 + 0.6 * np.sin(2 * w * t)))
    put("r_elbow.Rx", -ramp * (0.9 + 0.6 * np.sin(2 * w * t + 1.3)))
    put("l_hip.Rz", 0.05)
    put("r_hip.Rz", -0.05)
    put("l_knee.Rx", 0.05 + 0.03 * np.sin(w * t))
    put("r_knee.Rx", 0.05 + 0.03 * np.sin(w * t + 2.0))
    theta = np.clip(theta, sk.lower, sk.upper)
    return Motion(sk, theta, 1.0 / frame_rate, 1.0, "m", None)
