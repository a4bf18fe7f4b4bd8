"""Which joint of a recording stands for each point of the tracking model.

Every exporter names a human's joints its own way. A name is compared after
normalisation — the part after any ``namespace:``, lower case, without
spaces, dots, dashes and underscores, and also without a known rig prefix
(``mixamorig``, ``CC_Base_``, ``Bip01``, ``joint_``, Second Life's ``m`` in
``mShoulderLeft``) or a prefix every joint of the file shares (``Skeleton1_``)
— against each model point's words in order, with the side written as a
letter or a word, before or after (``LeftArm``, ``lShldr``, ``upperarm_l``,
``ShoulderLeft``). The families covered:

=============================  ==============================================================
Bandai-Namco, Unreal, Blender   ``UpperArm_L``, ``upperarm_l``, ``thigh_l``, ``calf_l``, ``upper_arm.L``
CMU (cgspeed 3dsMax / Daz)      ``LeftShoulder/LeftElbow/LeftWrist``, ``LeftArm/LeftForeArm/LeftHand``
CMU ASF-style                   ``root, lfemur, ltibia, lfoot, thorax, lowerneck, lhumerus, lradius, lwrist``
Mixamo                          ``mixamorig:LeftArm``, ``mixamorig:LeftUpLeg``, ``mixamorig:LeftLeg``
Second Life / QAvimator /       ``hip, abdomen, chest, neck, head, lCollar, lShldr, lForeArm, lHand,
MocapNET / MakeHuman            lThigh, lShin, lFoot``; the avatar's ``mPelvis, mShoulderLeft, ...``
Reallusion (CC3/CC4)            ``CC_Base_Hip, CC_Base_L_Upperarm, CC_Base_L_Forearm, CC_Base_L_Calf``
3ds Max Biped                   ``Bip01 L UpperArm``, ``Bip01 L Calf``
Xsens MVN                       ``Pelvis, LeftUpperArm, LeftForeArm, LeftUpperLeg, LeftLowerLeg``
MocapBank                       ``Hips, Chest2, LeftCollar, LeftShoulder, LeftElbow, LeftWrist, LeftHip, LeftKnee``
Rokoko                          ``Hips, LeftArm, LeftForeArm, LeftThigh, LeftShin, LeftFoot``
OptiTrack Motive                ``Hip, LUArm, LFArm, LHand, LThigh, LShin, LFoot``
Kinect-style                    ``SpineBase, ShoulderLeft, ElbowLeft, WristLeft, HipLeft, KneeLeft``
=============================  ==============================================================

Words are ordered so that a clavicle never stands for the shoulder when the
file also has an upper arm (Mixamo's and Xsens' ``LeftShoulder`` is a
clavicle, CMU 3dsMax's is the shoulder joint). A skeleton without a neck
(``Hips-Spine-Head``, ASF files from ``thorax`` to ``head``) gets one
synthesised on the bone into the head, and a skeleton whose chain ends at the
neck (a CMU cartwheel export) a head along the neck's direction (see
:func:`artrack.core.humans.tracking_skeleton`). Anything else is given by a
user mapping, ``joint_map={"l_shoulder": "LeftArm", ...}``, which wins over
the aliases.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field

from ..errors import SkeletonError, short

__all__ = ["MAPPED_POINTS", "CHAIN_PARENT", "JointMapping", "map_joints", "match_joint", "aliases", "normalise",
           "check_chain"]

#: the tracking model's points that a recording's joints stand for (the zero-length spine helper excluded)
MAPPED_POINTS = ("pelvis", "neck", "head", "l_shoulder", "l_elbow", "l_wrist", "r_shoulder", "r_elbow",
                 "r_wrist", "l_hip", "l_knee", "l_ankle", "r_hip", "r_knee", "r_ankle")

#: each mapped point's nearest mapped ancestor in the tracking model (the spine helper sits at the pelvis):
#: its joint in a recording must lie below that ancestor's joint (:func:`check_chain`)
CHAIN_PARENT = {"neck": "pelvis", "head": "neck", "l_shoulder": "pelvis", "l_elbow": "l_shoulder",
                "l_wrist": "l_elbow", "r_shoulder": "pelvis", "r_elbow": "r_shoulder", "r_wrist": "r_elbow",
                "l_hip": "pelvis", "l_knee": "l_hip", "l_ankle": "l_knee", "r_hip": "pelvis", "r_knee": "r_hip",
                "r_ankle": "r_knee"}

# Unsided points: whole normalised names, most specific first.
_CENTRAL = {
    "pelvis": ["hips", "pelvis", "hip", "root", "hipcenter", "spinebase", "hipsroot"],
    "neck": ["neck", "lowerneck", "neck1", "neck01", "necktwist01", "neckbase", "neck0", "shouldercenter",
             "spineshoulder", "upperchest"],
    "head": ["head"],
}
# Sided points: words, most specific first; each is tried with the side before or after, as a letter or a word.
_SIDED = {
    "shoulder": ["upperarm", "uparm", "uarm", "arm", "shldr", "humerus", "shoulder"],
    "elbow": ["lowerarm", "forearm", "farm", "loarm", "lowarm", "radius", "elbow"],
    "wrist": ["wrist", "hand"],
    "hip": ["upleg", "upperleg", "thigh", "femur", "hip"],
    "knee": ["lowerleg", "knee", "shin", "calf", "tibia", "loleg", "lowleg", "leg"],
    "ankle": ["ankle", "foot"],
}
_FORMS = ("{s}{w}", "{side}{w}", "{w}{s}", "{w}{side}")
_RIG_PREFIXES = re.compile(r"^(?:mixamorig|ccbase|bip0*1|joint|jnt|def)\d*")
_NOT_ALNUM = re.compile(r"[^0-9a-z]")
_SL_BONE = re.compile(r"^m[A-Z][a-z]")


def aliases(point: str) -> list:
    """The normalised names model point ``point`` is matched against, in order."""
    if point in _CENTRAL:
        return list(_CENTRAL[point])
    if point[:2] not in ("l_", "r_") or point[2:] not in _SIDED:
        raise SkeletonError(f"unknown model point {point!r}; the model's points are {list(MAPPED_POINTS)}")
    s = point[0]
    side = "left" if s == "l" else "right"
    return [f.format(s=s, side=side, w=w) for w in _SIDED[point[2:]] for f in _FORMS]


def _flat(text: str) -> str:
    return _NOT_ALNUM.sub("", text.lower())


def normalise(name: str, shared_prefix: str = "") -> list:
    """The keys a joint name is known by (its normalised forms, most literal first)."""
    base = name.rsplit(":", 1)[-1]
    keys = [_flat(base)]
    if shared_prefix and name.startswith(shared_prefix) and len(name) > len(shared_prefix):
        keys.append(_flat(name[len(shared_prefix):].rsplit(":", 1)[-1]))
    if _SL_BONE.match(base):  # Second Life avatar bones: mPelvis, mShoulderLeft
        keys.append(_flat(base[1:]))
    m = _RIG_PREFIXES.match(keys[0])
    if m and len(keys[0]) > m.end():
        keys.append(keys[0][m.end():])
    return list(dict.fromkeys(x for x in keys if x))


def _shared_prefix(names) -> str:
    """A prefix every name shares that ends at a separator (``Skeleton1_``), else ''."""
    if len(names) < 2:
        return ""
    common = os.path.commonprefix(list(names))
    cut = max(common.rfind(c) for c in " _.:-|")
    return common[:cut + 1] if cut >= 0 else ""


@dataclass(frozen=True)
class JointMapping:
    """Model point -> the recording's joint.

    Attributes
    ----------
    joints : dict point -> joint name, or None where nothing matched
    how : dict point -> "alias", "user", "synthesised" or "missing"
    synthesised : dict point -> (from_joint, to_joint): a point made on that bone
        (the neck, between the chest and the head, where a skeleton has none; the head, along the
        neck's direction beyond the neck, where a skeleton's chain ends at the neck)
    file_joints : tuple of the recording's joint names
    """

    joints: dict
    how: dict
    synthesised: dict = field(default_factory=dict)
    file_joints: tuple = ()

    @property
    def missing(self) -> list:
        return [p for p in MAPPED_POINTS if self.how[p] == "missing"]

    @property
    def complete(self) -> bool:
        return not self.missing

    def error(self, skeleton_name: str = "") -> SkeletonError:
        """The error to raise when the mapping is incomplete: model points, file joints, what did not match."""
        shown = _names(self.file_joints)
        more = ""
        matched = {p: j if len(j) <= 60 else j[:60] + "…" for p, j in self.joints.items() if j is not None}
        # the advice first: a long list of the file's joints may be cut where the message is shown
        return SkeletonError(
            f"cannot map skeleton {short(skeleton_name)} onto the tracking model: no joint matched the model's "
            f"points {self.missing}. Name them with joint_map={{'{self.missing[0]}': '<joint>', ...}} "
            f"(on the command line: --joint-map FILE.toml with lines like {self.missing[0]} = \"<joint>\"). "
            f"Model points: {list(MAPPED_POINTS)}. Matched: {matched}. The file's joints: {shown}{more}.")


def map_joints(joint_names, joint_map: dict | None = None, parents=None) -> JointMapping:
    """Map a recording's joints onto the tracking model's points.

    Parameters
    ----------
    joint_names : the recording's joint names (sequence of str)
    joint_map : optional ``{model point: joint name}`` that wins over the aliases
    parents : optional parent index of each joint; with it a missing neck is
        synthesised on the bone into the head

    Never raises for an incomplete mapping: see :attr:`JointMapping.missing`
    and :meth:`JointMapping.error`. A ``joint_map`` naming an unknown model
    point or a joint the recording lacks is a :class:`SkeletonError`.
    """
    names = [str(n) for n in joint_names]
    user = {}
    for point, joint in (joint_map or {}).items():
        if point not in MAPPED_POINTS:
            raise SkeletonError(f"joint_map: {point!r} is not a point of the tracking model; its points are "
                                f"{list(MAPPED_POINTS)}")
        if joint not in names:
            folded = [n for n in names if n.lower() == str(joint).lower()]
            if len(folded) != 1:
                raise SkeletonError(f"joint_map: {point!r} = {short(str(joint))}, but the file has no joint "
                                    f"{short(str(joint))}; its joints are {_names(names)}")
            joint = folded[0]
        if joint in user.values():
            other = next(p for p, j in user.items() if j == joint)
            raise SkeletonError(f"joint_map: {other!r} and {point!r} are both mapped to the joint {joint!r}; "
                                "each point of the tracking model needs a joint of its own")
        user[point] = joint
    prefix = _shared_prefix(names)
    index = {}
    for rank in range(3):  # literal names first, then with prefixes stripped
        for n in names:
            keys = normalise(n, prefix)
            if rank < len(keys):
                index.setdefault(keys[rank], n)
            if rank == 2:
                for k in keys[3:]:
                    index.setdefault(k, n)
    used = set(user.values())
    joints, how = {}, {}
    for point in MAPPED_POINTS:
        if point in user:
            joints[point], how[point] = user[point], "user"
            continue
        joints[point], how[point] = None, "missing"
        for alias in aliases(point):
            found = index.get(alias)
            if found is not None and found not in used:
                joints[point], how[point] = found, "alias"
                used.add(found)
                break
    if parents is not None:
        check_chain(names, parents, joints, how)
    synthesised = {}
    if joints["neck"] is None and joints["head"] is not None and parents is not None:
        parent = int(parents[names.index(joints["head"])])
        if parent >= 0:
            synthesised["neck"] = (names[parent], joints["head"])
            how["neck"] = "synthesised"
    if joints["head"] is None and joints["neck"] is not None and parents is not None:
        bone = _neck_direction(names, parents, joints["neck"], joints)
        if bone is not None:
            synthesised["head"] = bone
            how["head"] = "synthesised"
    return JointMapping(joints=joints, how=how, synthesised=synthesised, file_joints=tuple(names))


def _neck_direction(names, parents, neck: str, joints: dict):
    """The bone ``(a, b)`` along whose direction a head is synthesised when the skeleton's chain ends at
    ``neck``: the neck to its End Site (``<neck>_end``: the file's own neck bone), else the neck's parent
    to the neck. None when the chain does not end there — a child of the neck that is neither an End Site
    nor on the way to a mapped point (the shoulders) may be an unrecognised head, for the user to map —
    or when the neck is the root."""
    parents = [int(p) for p in parents]
    i = names.index(neck)
    on_the_way = set()
    for j in (names.index(v) for v in joints.values() if v is not None and v in names):
        seen = 0
        while j >= 0 and j not in on_the_way and seen <= len(parents):
            on_the_way.add(j)
            j, seen = parents[j], seen + 1
    children = [k for k, p in enumerate(parents) if p == i]
    ends = [k for k in children if names[k].startswith(f"{neck}_end") and k not in parents]
    if any(k not in on_the_way and k not in ends for k in children):
        return None
    if len(ends) == 1:
        return (neck, names[ends[0]])
    return (names[parents[i]], neck) if parents[i] >= 0 else None


def _names(names, most: int = 120) -> str:
    """A recording's joint names as echoed in an error: at most ``most``, each shortened."""
    more = f", ... ({len(names) - most} more)" if len(names) > most else ""
    return "[" + ", ".join(short(str(n)) for n in list(names)[:most]) + more + "]"


def check_chain(names, parents, joints: dict, how: dict | None = None) -> None:
    """Refuse a mapping that breaks the model's chain: every mapped point's joint must lie below the joint of
    its :data:`CHAIN_PARENT` in the recording's tree (``pelvis = "Head"`` with ``head = "Hips"`` would
    track a body upside down without a word). :class:`SkeletonError` naming both points and joints."""
    index = {n: i for i, n in enumerate(names)}
    parents = [int(p) for p in parents]

    def below(j: int, ancestor: int) -> bool:
        seen = 0
        j = parents[j]
        while j >= 0 and seen <= len(parents):  # bounded: a corrupt parent list cannot loop
            if j == ancestor:
                return True
            j, seen = parents[j], seen + 1
        return False

    for point, parent in CHAIN_PARENT.items():
        a, b = joints.get(point), joints.get(parent)
        if a is None or b is None or a not in index or b not in index:
            continue
        if not below(index[a], index[b]):
            by = "" if how is None else f" (mapped by {how.get(point)} and {how.get(parent)})"
            raise SkeletonError(f"joint_map: {point!r} = {short(a)} is not below {parent!r} = {short(b)} in "
                                f"the file's skeleton{by}, but the tracking model's chain runs {parent} -> "
                                f"{point}; map the points to joints in that order (--joint-map FILE.toml)")


def match_joint(joint_names, point: str) -> str | None:
    """The name among ``joint_names`` that stands for model point ``point``, or None."""
    if point == "spine":
        point = "pelvis"
    return map_joints(joint_names).joints.get(point)
