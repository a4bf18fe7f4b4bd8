"""A corpus of small BVH files in each exporter's naming and layout, written by the tests.

:func:`make_bvh` writes a human (an adult or a child, of a given standing
height) as one exporter would: its joint names, which joints it has (a neck
or none, clavicles, a hand's fingers, legs only), its unit, its up axis, its
rotation order, position channels on the root or on every joint, and the
text layout (line endings, tabs or spaces, scientific notation). Each body
point's position is a fraction of the standing height (Drillis & Contini
proportions for the adult, a 4-6-year-old's for the child), so a test knows
the true segment lengths in metres.
"""

from __future__ import annotations

import numpy as np

# canonical points: (parent, position as fractions of the height: x = the person's left, y = up, z = forward)
ADULT = {
    "pelvis": (None, (0.0, 0.55, 0.0)),
    "spine": ("pelvis", (0.0, 0.65, -0.01)),
    "chest": ("spine", (0.0, 0.75, -0.01)),
    "neck": ("chest", (0.0, 0.84, 0.0)),
    "head": ("neck", (0.0, 0.90, 0.01)),
    "l_collar": ("chest", (0.02, 0.80, 0.0)),
    "l_shoulder": ("l_collar", (0.11, 0.81, 0.0)),
    "l_elbow": ("l_shoulder", (0.11, 0.624, 0.0)),
    "l_wrist": ("l_elbow", (0.11, 0.478, 0.0)),
    "l_hip": ("pelvis", (0.055, 0.53, 0.0)),
    "l_knee": ("l_hip", (0.055, 0.285, 0.0)),
    "l_ankle": ("l_knee", (0.055, 0.039, 0.0)),
}
CHILD = {
    "pelvis": (None, (0.0, 0.50, 0.0)),
    "spine": ("pelvis", (0.0, 0.60, -0.01)),
    "chest": ("spine", (0.0, 0.70, -0.01)),
    "neck": ("chest", (0.0, 0.81, 0.0)),
    "head": ("neck", (0.0, 0.87, 0.01)),
    "l_collar": ("chest", (0.02, 0.77, 0.0)),
    "l_shoulder": ("l_collar", (0.10, 0.78, 0.0)),
    "l_elbow": ("l_shoulder", (0.10, 0.605, 0.0)),
    "l_wrist": ("l_elbow", (0.10, 0.47, 0.0)),
    "l_hip": ("pelvis", (0.05, 0.478, 0.0)),
    "l_knee": ("l_hip", (0.05, 0.256, 0.0)),
    "l_ankle": ("l_knee", (0.05, 0.041, 0.0)),
}
END_SITES = {"head": (0.0, 0.10, 0.0), "l_wrist": (0.0, -0.10, 0.0), "l_ankle": (0.0, -0.035, 0.1)}
FINGERS = ("Thumb", "Index", "Middle", "Ring", "Pinky")

# exporter -> canonical point -> joint name ("{L}"/"{R}" or "{Left}"/"{Right}" or "{l}"/"{r}" for the side)
FAMILIES = {
    "secondlife": {"pelvis": "hip", "spine": "abdomen", "chest": "chest", "neck": "neck", "head": "head",
                   "collar": "{l}Collar", "shoulder": "{l}Shldr", "elbow": "{l}ForeArm", "wrist": "{l}Hand",
                   "hip": "{l}Thigh", "knee": "{l}Shin", "ankle": "{l}Foot"},
    "reallusion": {"pelvis": "CC_Base_Hip", "spine": "CC_Base_Waist", "chest": "CC_Base_Spine02",
                   "neck": "CC_Base_NeckTwist01", "head": "CC_Base_Head", "collar": "CC_Base_{L}_Clavicle",
                   "shoulder": "CC_Base_{L}_Upperarm", "elbow": "CC_Base_{L}_Forearm", "wrist": "CC_Base_{L}_Hand",
                   "hip": "CC_Base_{L}_Thigh", "knee": "CC_Base_{L}_Calf", "ankle": "CC_Base_{L}_Foot"},
    "asf": {"pelvis": "root", "spine": "lowerback", "chest": "thorax", "head": "head", "collar": "{l}clavicle",
            "shoulder": "{l}humerus", "elbow": "{l}radius", "wrist": "{l}wrist", "hip": "{l}femur",
            "knee": "{l}tibia", "ankle": "{l}foot"},
    "mixamo": {"pelvis": "mixamorig:Hips", "spine": "mixamorig:Spine", "chest": "mixamorig:Spine1",
               "neck": "mixamorig:Neck", "head": "mixamorig:Head", "collar": "mixamorig:{Left}Shoulder",
               "shoulder": "mixamorig:{Left}Arm", "elbow": "mixamorig:{Left}ForeArm",
               "wrist": "mixamorig:{Left}Hand", "hip": "mixamorig:{Left}UpLeg", "knee": "mixamorig:{Left}Leg",
               "ankle": "mixamorig:{Left}Foot"},
    "noneck": {"pelvis": "Hips", "spine": "Spine", "head": "Head", "shoulder": "{Left}Arm",
               "elbow": "{Left}ForeArm", "wrist": "{Left}Hand", "hip": "{Left}UpLeg", "knee": "{Left}Leg",
               "ankle": "{Left}Foot"},
    "biped": {"pelvis": "Bip01 Pelvis", "spine": "Bip01 Spine", "chest": "Bip01 Spine1", "neck": "Bip01 Neck",
              "head": "Bip01 Head", "collar": "Bip01 {L} Clavicle", "shoulder": "Bip01 {L} UpperArm",
              "elbow": "Bip01 {L} Forearm", "wrist": "Bip01 {L} Hand", "hip": "Bip01 {L} Thigh",
              "knee": "Bip01 {L} Calf", "ankle": "Bip01 {L} Foot"},
    "xsens": {"pelvis": "Pelvis", "spine": "L5", "chest": "T8", "neck": "Neck", "head": "Head",
              "collar": "{Left}Shoulder", "shoulder": "{Left}UpperArm", "elbow": "{Left}ForeArm",
              "wrist": "{Left}Hand", "hip": "{Left}UpperLeg", "knee": "{Left}LowerLeg", "ankle": "{Left}Foot"},
    "rokoko": {"pelvis": "Hips", "spine": "Spine1", "chest": "Spine4", "neck": "Neck", "head": "Head",
               "collar": "{Left}Shoulder", "shoulder": "{Left}Arm", "elbow": "{Left}ForeArm",
               "wrist": "{Left}Hand", "hip": "{Left}Thigh", "knee": "{Left}Shin", "ankle": "{Left}Foot"},
    "motive": {"pelvis": "Skeleton1_Hip", "spine": "Skeleton1_Ab", "chest": "Skeleton1_Chest",
               "neck": "Skeleton1_Neck", "head": "Skeleton1_Head", "collar": "Skeleton1_{L}Shoulder",
               "shoulder": "Skeleton1_{L}UArm", "elbow": "Skeleton1_{L}FArm", "wrist": "Skeleton1_{L}Hand",
               "hip": "Skeleton1_{L}Thigh", "knee": "Skeleton1_{L}Shin", "ankle": "Skeleton1_{L}Foot"},
    "mocapnet": {"pelvis": "hip", "spine": "abdomen", "chest": "chest", "neck": "neck", "head": "head",
                 "collar": "{l}collar", "shoulder": "{l}shoulder", "elbow": "{l}elbow", "wrist": "{l}hand",
                 "hip": "{l}hip", "knee": "{l}knee", "ankle": "{l}foot"},
    "unreal": {"pelvis": "pelvis", "spine": "spine_01", "chest": "spine_03", "neck": "neck_01", "head": "head",
               "collar": "clavicle_{l}", "shoulder": "upperarm_{l}", "elbow": "lowerarm_{l}", "wrist": "hand_{l}",
               "hip": "thigh_{l}", "knee": "calf_{l}", "ankle": "foot_{l}"},
    # MocapBank's free clips (the naming of bvhtoolbox 0.1.3's test_mocapbank.bvh): a collar
    # before a "Shoulder" that is the upper arm
    "mocapbank": {"pelvis": "Hips", "spine": "Chest", "chest": "Chest2", "neck": "Neck", "head": "Head",
                  "collar": "{Left}Collar", "shoulder": "{Left}Shoulder", "elbow": "{Left}Elbow",
                  "wrist": "{Left}Wrist", "hip": "{Left}Hip", "knee": "{Left}Knee", "ankle": "{Left}Ankle"},
    "secondlife_avatar": {"pelvis": "mPelvis", "spine": "mTorso", "chest": "mChest", "neck": "mNeck",
                          "head": "mHead", "collar": "mCollar{Left}", "shoulder": "mShoulder{Left}",
                          "elbow": "mElbow{Left}", "wrist": "mWrist{Left}", "hip": "mHip{Left}",
                          "knee": "mKnee{Left}", "ankle": "mAnkle{Left}"},
}
#: the model point each canonical point stands for (the spine and chest stand for none)
MODEL_POINT = {"pelvis": "pelvis", "neck": "neck", "head": "head", "shoulder": "shoulder", "elbow": "elbow",
               "wrist": "wrist", "hip": "hip", "knee": "knee", "ankle": "ankle"}
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254, "cmu": 0.0254 / 0.45}


def joint_name(family: str, point: str) -> str | None:
    """The exporter's name of canonical point ``point`` (``l_shoulder``, ``pelvis``...), or None."""
    names = FAMILIES[family]
    if point[:2] in ("l_", "r_"):
        s = point[0]
        t = names.get(point[2:])
        if t is None:
            return None
        return t.format(l=s, L=s.upper(), Left="Left" if s == "l" else "Right",
                        left="left" if s == "l" else "right")
    return names.get(point)


def expected_mapping(family: str) -> dict:
    """Model point -> the joint name the mapping should pick (None where it must be synthesised)."""
    out = {}
    for point in ("pelvis", "neck", "head"):
        out[point] = joint_name(family, point)
    for side in "lr":
        for p in ("shoulder", "elbow", "wrist", "hip", "knee", "ankle"):
            out[f"{side}_{p}"] = joint_name(family, f"{side}_{p}")
    return out


def _points(body: str, parts: str):
    table = ADULT if body == "adult" else CHILD
    pts = {}
    for name, (parent, pos) in table.items():
        pts[name] = (parent, np.array(pos))
        if name.startswith("l_"):
            rparent = None if parent is None else ("r_" + parent[2:] if parent.startswith("l_") else parent)
            pts["r_" + name[2:]] = (rparent, np.array(pos) * [-1, 1, 1])
    if parts == "legs":
        keep = {"pelvis", "l_hip", "l_knee", "l_ankle", "r_hip", "r_knee", "r_ankle"}
        pts = {k: v for k, v in pts.items() if k in keep}
    return pts


def make_bvh(family: str = "mixamo", *, height_m: float = 1.75, body: str = "adult", unit: str = "cm",
             up: str = "Y", parts: str = "full", newline: str = "\n", indent: str = "\t", sci: bool = False,
             frames: int = 3, positions_everywhere: bool = False, rotation_order: str = "ZXY",
             trailing: tuple = (), extra_frames: int = 0, seed: int = 0) -> str:
    """The text of one BVH file (see the module docstring); ``parts``: "full", "legs" or "hand"."""
    rng = np.random.default_rng(seed)
    k = height_m / UNITS[unit]  # file units per height fraction

    def to_file(v):  # Y-up canonical -> the file's frame
        v = np.asarray(v, float) * k
        return np.array([v[0], -v[2], v[1]]) if up == "Z" else v

    fmt = (lambda v: f"{v:.6e}") if sci else (lambda v: f"{v:.6f}")
    if parts == "hand":
        pts = {"l_wrist": (None, np.array([0.11, 0.478, 0.0]))}
        for i, f in enumerate(FINGERS):
            prev = "l_wrist"
            for seg in range(1, 4):
                name = f"LeftHand{f}{seg}"
                x = 0.11 + (i - 2) * 0.012
                y = 0.478 - (0.05 if f != "Thumb" else 0.02) - 0.02 * (seg - 1)
                pts[name] = (prev, np.array([x, y, 0.01 if f == "Thumb" else 0.0]))
                prev = name
        names = {p: ("LeftHand" if p == "l_wrist" else p) for p in pts}
        ends = {f"LeftHand{f}3": (0.0, -0.016, 0.0) for f in FINGERS}
    else:
        pts = _points(body, parts)
        names = {p: joint_name(family, p) for p in pts}
        # points the family lacks are skipped: their children hang from the nearest ancestor it has
        ends = {p: END_SITES[p if p[:2] not in ("l_", "r_") else "l_" + p[2:]] for p in pts
                if (p if p[:2] not in ("l_", "r_") else "l_" + p[2:]) in END_SITES}
        ends = {p: (np.array(e) * ([-1, 1, 1] if p.startswith("r_") else 1)) for p, e in ends.items()}

    def present_parent(p):
        q = pts[p][0]
        while q is not None and names.get(q) is None:
            q = pts[q][0]
        return q

    order = [p for p in pts if names.get(p) is not None]
    kids = {p: [] for p in order}
    root = None
    for p in order:
        q = present_parent(p)
        if q is None:
            root = p
        else:
            kids[q].append(p)
    rot_channels = " ".join(f"{a}rotation" for a in rotation_order)
    out = ["HIERARCHY"]
    channel_list = []  # (point, kind) per channel group, in file order

    def emit(p, depth, parent):
        ind = indent * depth
        off = to_file(pts[p][1] - (pts[parent][1] if parent is not None else 0.0)) if parent is not None \
            else to_file(pts[p][1])
        out.append(f"{ind}{'ROOT' if parent is None else 'JOINT'} {names[p]}")
        out.append(f"{ind}{{")
        out.append(f"{ind}{indent}OFFSET " + " ".join(fmt(v) for v in off))
        if parent is None or positions_everywhere:
            out.append(f"{ind}{indent}CHANNELS 6 Xposition Yposition Zposition {rot_channels}")
            channel_list.append((p, "pos", off))
        else:
            out.append(f"{ind}{indent}CHANNELS 3 {rot_channels}")
            channel_list.append((p, "rot", None))
        for c in kids[p]:
            emit(c, depth + 1, p)
        if p in ends:
            e = to_file(ends[p])
            out.append(f"{ind}{indent}End Site")
            out.append(f"{ind}{indent}{{")
            out.append(f"{ind}{indent}{indent}OFFSET " + " ".join(fmt(v) for v in e))
            out.append(f"{ind}{indent}}}")
        out.append(f"{ind}}}")

    emit(root, 0, None)
    out += ["MOTION", f"Frames: {frames}", "Frame Time: 0.0333333"]
    for t in range(frames + extra_frames):
        row = []
        for p, kind, off in channel_list:
            if kind == "pos":
                row += [fmt(v) for v in off]
            row += [fmt(v) for v in rng.uniform(-8, 8, 3)]
        out.append(" ".join(row))
    out += list(trailing)
    return newline.join(out) + newline


def write(tmp_path, text: str, name: str = "clip.bvh"):
    p = tmp_path / name
    p.write_bytes(text.encode())
    return p
