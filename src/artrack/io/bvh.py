"""Reading and writing BVH motion capture.

A BVH file holds a HIERARCHY (joints with an OFFSET and CHANNELS, End Sites)
and a MOTION block (one line of channel values a frame). :func:`read_bvh`
turns it into a :class:`Motion`: the file's full :class:`~artrack.core.skeleton.Skeleton`
and the pose of every frame, ``theta`` (T, D), in radians and metres.

Conventions followed (those of most BVH tools):

* Every channel becomes one degree of freedom, in file order. Any number of
  channels per joint and any rotation order are accepted; rotation channels
  compose intrinsically in the order listed (``Zrotation Xrotation Yrotation``
  means R = R_z R_x R_y).
* Position channels replace the joint's OFFSET along their axis (the offset
  component is kept only where no channel overrides it) and are applied before
  the rotations, for the root and for any other joint alike.
* End Sites become points named ``<parent>_end``.
* Lengths are converted to metres, by an explicit ``scale`` (metres per file
  unit) or by detecting the unit from the skeleton's standing height (see
  :func:`detect_scale`).

Malformed input raises :class:`BVHError` naming the file and the line.
"""

from __future__ import annotations

import math
import os
import re

import numpy as np

from ._files import atomic_path
from ..core.motion import Motion
from ..core.skeleton import ROTATION, TRANSLATION, Skeleton, anthropometric_radii, default_bones
from ..errors import ArgumentError, BVHError

__all__ = ["BVHError", "Motion", "read_bvh", "write_bvh", "detect_scale", "UNITS"]

#: metres per file unit for the units :func:`detect_scale` recognises.
UNITS = {
    "m": 1.0,
    "cm": 0.01,
    "mm": 0.001,
    "inch": 0.0254,
    "cmu": 0.0254 / 0.45,  # CMU mocap: 1 unit = 1/0.45 inch
}

_CHANNELS = {
    "Xposition": (TRANSLATION, 0), "Yposition": (TRANSLATION, 1), "Zposition": (TRANSLATION, 2),
    "Xrotation": (ROTATION, 0), "Yrotation": (ROTATION, 1), "Zrotation": (ROTATION, 2),
}


# --------------------------------------------------------------------------- reading
class _Tokens:
    def __init__(self, path, lines):
        self.path = path
        self.items = []  # (token, line_no)
        self.lines = lines

    def error(self, line, msg):
        raise BVHError(self.path, line, msg)


def _tokenize_hierarchy(path, lines):
    toks = []
    for no, line in enumerate(lines, start=1):
        if line.strip().upper() == "MOTION":
            return toks, no
        for t in line.replace("{", " { ").replace("}", " } ").split():
            toks.append((t, no))
    last = len(lines)
    raise BVHError(path, last, "no MOTION section: the file ends inside the HIERARCHY (truncated file?)")


def _float(path, tok, line, what):
    try:
        v = float(tok)
    except ValueError:
        raise BVHError(path, line, f"{what}: expected a number, got {tok!r}") from None
    if not math.isfinite(v):
        raise BVHError(path, line, f"{what}: non-finite value {tok!r}")
    return v


def _parse_hierarchy(path, toks):
    """Returns a list of joints: dict(name, parent, offset, channels, end, line)."""
    joints = []
    pos = 0

    def take(expect=None):
        nonlocal pos
        if pos >= len(toks):
            line = toks[-1][1] if toks else 1
            raise BVHError(path, line, "unexpected end of the HIERARCHY (truncated file?)")
        tok, line = toks[pos]
        pos += 1
        if expect is not None and tok.upper() != expect.upper():
            raise BVHError(path, line, f"expected {expect!r}, got {tok!r}")
        return tok, line

    tok, line = take()
    if tok.upper() != "HIERARCHY":
        raise BVHError(path, line, f"a BVH file must start with HIERARCHY, got {tok!r}")
    tok, line = take()
    if tok.upper() != "ROOT":
        raise BVHError(path, line, f"expected ROOT, got {tok!r}")

    def parse_joint(parent, is_end, name_line):
        name, line = (f"{joints[parent]['name']}_end", name_line) if is_end else take()
        if is_end:
            take("Site") if toks[pos][0].lower() == "site" else None
        take("{")
        joint = dict(name=name, parent=parent, offset=None, channels=[], end=is_end, line=line)
        index = len(joints)
        joints.append(joint)
        while True:
            tok, tline = take()
            key = tok.upper()
            if key == "OFFSET":
                vals = [take() for _ in range(3)]
                joint["offset"] = [_float(path, t, l, "OFFSET") for t, l in vals]
            elif key == "CHANNELS":
                if is_end:
                    raise BVHError(path, tline, "an End Site cannot have CHANNELS")
                ntok, nline = take()
                try:
                    n = int(ntok)
                except ValueError:
                    raise BVHError(path, nline, f"CHANNELS count must be an integer, got {ntok!r}") from None
                if n < 0 or n > 64:
                    raise BVHError(path, nline, f"implausible CHANNELS count {n}")
                chans = []
                for _ in range(n):
                    ctok, cline = take()
                    if ctok not in _CHANNELS:
                        # accept any capitalisation, reject anything else
                        fixed = ctok[:1].upper() + ctok[1:].lower()
                        if fixed not in _CHANNELS:
                            raise BVHError(path, cline, f"unknown channel name {ctok!r} for joint {name!r}")
                        ctok = fixed
                    chans.append(ctok)
                if len(set(chans)) != len(chans):
                    raise BVHError(path, nline, f"repeated channel in {chans} for joint {name!r}")
                joint["channels"] = chans
            elif key == "JOINT":
                if is_end:
                    raise BVHError(path, tline, "an End Site cannot have children")
                parse_joint(index, False, tline)
            elif key == "END":
                if is_end:
                    raise BVHError(path, tline, "an End Site cannot have children")
                parse_joint(index, True, tline)
            elif key == "}":
                break
            else:
                raise BVHError(path, tline, f"unexpected token {tok!r} in joint {name!r}")
        if joint["offset"] is None:
            raise BVHError(path, line, f"joint {name!r} has no OFFSET")

    parse_joint(-1, False, line)
    if pos != len(toks):
        tok, line = toks[pos]
        raise BVHError(path, line, f"unexpected {tok!r} after the root joint (only one ROOT is supported)")
    return joints


def _parse_motion(path, lines, start, n_channels):
    """Parse MOTION starting at 1-based line ``start`` (the MOTION line)."""
    i = start  # index of the line after MOTION (0-based == start)

    def next_nonempty(i):
        while i < len(lines) and not lines[i].strip():
            i += 1
        return i

    i = next_nonempty(i)
    if i >= len(lines):
        raise BVHError(path, len(lines), "missing 'Frames:' line after MOTION")
    m = re.match(r"\s*Frames\s*:\s*(\S+)\s*$", lines[i], re.I)
    if not m:
        raise BVHError(path, i + 1, f"expected 'Frames: <count>', got {lines[i].strip()!r}")
    try:
        n_frames = int(m.group(1))
    except ValueError:
        raise BVHError(path, i + 1, f"frame count must be an integer, got {m.group(1)!r}") from None
    if n_frames < 0:
        raise BVHError(path, i + 1, f"negative frame count {n_frames}")
    i = next_nonempty(i + 1)
    if i >= len(lines):
        raise BVHError(path, len(lines), "missing 'Frame Time:' line")
    m = re.match(r"\s*Frame\s+Time\s*:\s*(\S+)\s*$", lines[i], re.I)
    if not m:
        raise BVHError(path, i + 1, f"expected 'Frame Time: <seconds>', got {lines[i].strip()!r}")
    frame_time = _float(path, m.group(1), i + 1, "Frame Time")
    if frame_time <= 0:
        raise BVHError(path, i + 1, f"Frame Time must be positive, got {frame_time}")
    data_start = i + 1
    rows = []
    for k in range(data_start, len(lines)):
        text = lines[k].strip()
        if not text:
            continue
        parts = text.split()
        if len(rows) >= n_frames:
            raise BVHError(path, k + 1, f"more frame lines than the {n_frames} declared by 'Frames:'")
        if len(parts) != n_channels:
            raise BVHError(path, k + 1, f"frame {len(rows)} has {len(parts)} values, expected {n_channels} "
                                        f"(one per channel)")
        try:
            row = np.array(parts, dtype=np.float64)
        except ValueError:
            bad = next(p for p in parts if not _is_number(p))
            raise BVHError(path, k + 1, f"frame {len(rows)}: non-numeric value {bad!r}") from None
        if not np.all(np.isfinite(row)):
            raise BVHError(path, k + 1, f"frame {len(rows)}: non-finite value")
        rows.append(row)
    if len(rows) != n_frames:
        raise BVHError(path, len(lines), f"'Frames:' declares {n_frames} frames but the file has {len(rows)} "
                                         f"frame lines (truncated file?)")
    data = np.array(rows).reshape(n_frames, n_channels)
    return data, frame_time


def _is_number(s):
    try:
        float(s)
        return True
    except ValueError:
        return False


def detect_scale(offsets_file_units: np.ndarray, parents: np.ndarray, positions_file_units=None):
    """Guess the file's length unit from the skeleton's standing height.

    The height is the vertical extent of the joints (largest bounding-box side
    of the first frame's positions, or of the rest pose when no positions are
    given). A person's joints span 1.2-2.0 m; each candidate unit of
    :data:`UNITS` turns the height into metres, and the one closest (in log
    scale) to 1.6 m wins.

    Returns ``(scale, unit_name, height_in_file_units)``.
    """
    if positions_file_units is None:
        J = len(parents)
        rest = np.zeros((J, 3))
        for j in range(1, J):
            rest[j] = rest[parents[j]] + offsets_file_units[j]
        positions_file_units = rest
    extent = np.ptp(np.asarray(positions_file_units).reshape(-1, 3), axis=0)
    height = float(np.max(extent))
    if not height > 0:
        raise ArgumentError("cannot detect units: the skeleton has zero size")
    best = min(UNITS.items(), key=lambda kv: abs(math.log(height * kv[1] / 1.6)))
    return best[1], best[0], height


def read_bvh(path, scale: float | None = None) -> Motion:
    """Read a BVH file.

    Parameters
    ----------
    path : str or path-like
    scale : float, optional
        Metres per file unit. By default detected from the standing height
        (:func:`detect_scale`); ``Motion.units`` reports the choice.

    Returns
    -------
    Motion with ``.skeleton`` (the file's full skeleton), ``.theta`` (T, D),
    ``.frame_time``, ``.joint_names``.
    """
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as exc:
        raise BVHError(path, None, f"cannot read file: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    lines = text.splitlines()
    if not lines:
        raise BVHError(path, 1, "empty file")
    toks, motion_line = _tokenize_hierarchy(path, lines)
    joints = _parse_hierarchy(path, toks)
    n_channels = sum(len(j["channels"]) for j in joints)
    data, frame_time = _parse_motion(path, lines, motion_line, n_channels)
    if data.shape[0] == 0:
        raise BVHError(path, motion_line, "the file has no frames")

    J = len(joints)
    parents = np.array([j["parent"] for j in joints])
    file_offsets = np.array([j["offset"] for j in joints], dtype=float)
    dof_joint, dof_kind, dof_axis, dof_names, channel_names = [], [], [], [], []
    offsets = file_offsets.copy()
    types = []
    for index, j in enumerate(joints):
        nrot = ntr = 0
        for ch in j["channels"]:
            kind, ax = _CHANNELS[ch]
            axis = np.zeros(3)
            axis[ax] = 1.0
            dof_joint.append(index)
            dof_kind.append(kind)
            dof_axis.append(axis)
            dof_names.append(f"{j['name']}.{ch}")
            channel_names.append(ch)
            if kind == TRANSLATION:
                offsets[index, ax] = 0.0
                ntr += 1
            else:
                nrot += 1
        if ntr == 0 and nrot == 0:
            types.append("fixed")
        elif ntr == 0 and nrot == 3:
            types.append("ball")
        elif ntr == 0 and nrot == 1:
            types.append("hinge")
        elif ntr == 3 and nrot == 3 and index == 0:
            types.append("root")
        else:
            types.append("free")
    D = len(dof_names)
    names = [j["name"] for j in joints]
    # what the file fixes, whatever the unit: the tree, the channels, no limits
    structure = dict(joint_names=names, parents=parents, joint_types=types, dof_joint=dof_joint,
                     dof_kind=dof_kind, dof_axis=np.array(dof_axis).reshape(-1, 3), dof_names=dof_names,
                     lower=np.full(D, -np.inf), upper=np.full(D, np.inf), end_effectors=np.arange(J))
    rot = np.array(dof_kind) == ROTATION
    theta = data.copy()
    theta[:, rot] = np.deg2rad(theta[:, rot])
    if scale is None:
        # the unit from the first frame's joint positions, in file units
        from ..core.kinematics import forward_kinematics
        probe = Skeleton(**structure, offsets=offsets, bones=np.zeros((0, 2)), radii=np.zeros(0), name="probe")
        first = forward_kinematics(probe, theta[0], backend="numpy")
        scale, units, _ = detect_scale(file_offsets, parents, first)
    else:
        scale = float(scale)
        if not (scale > 0 and math.isfinite(scale)):
            raise ArgumentError(f"scale must be a positive number of metres per file unit, got {scale}")
        units = next((k for k, v in UNITS.items() if abs(v - scale) < 1e-12 * v), f"{scale:g} m")
    theta[:, ~rot] *= scale
    rest_offsets = file_offsets * scale  # bones are the non-zero OFFSETs, whatever the channels say
    bones = default_bones(parents, rest_offsets)
    radii = anthropometric_radii(np.linalg.norm(rest_offsets[bones[:, 1]], axis=1), names, bones)
    skeleton = Skeleton(**structure, offsets=offsets * scale, bones=bones, radii=radii,
                        name=os.path.splitext(os.path.basename(path))[0])
    return Motion(skeleton, theta, frame_time, scale, units, path, tuple(channel_names))


# --------------------------------------------------------------------------- writing
def _channel_name(skeleton: Skeleton, n: int) -> str:
    axis = skeleton.dof_axis[n]
    k = int(np.argmax(np.abs(axis)))
    if not (abs(axis[k] - 1.0) < 1e-9 and np.sum(np.abs(axis)) - 1.0 < 1e-9):
        raise ArgumentError(f"cannot write DoF {skeleton.dof_names[n]!r} to BVH: its axis {axis} is not "
                         f"a positive coordinate axis")
    kind = "position" if skeleton.dof_kind[n] == TRANSLATION else "rotation"
    return "XYZ"[k] + kind


def write_bvh(path, motion: Motion, units: str | float | None = None, precision: int = 9) -> None:
    """Write a motion as BVH.

    Lengths are written in ``units`` (a name of :data:`UNITS` or metres per
    unit; default: the unit the motion was read in, metres otherwise) and
    angles in degrees. Leaves without DoFs become End Sites; every other point
    is a JOINT listing its translation channels first, then its rotations in
    order. Reading the file back gives the same joint positions.
    """
    if not isinstance(motion, Motion):
        raise TypeError(f"write_bvh writes a Motion, got {type(motion).__name__}")
    sk = motion.skeleton
    if units is None:
        scale = motion.scale
    elif isinstance(units, str):
        if units not in UNITS:
            raise ArgumentError(f"units must be one of {sorted(UNITS)} or metres per unit, got {units!r}")
        scale = UNITS[units]
    else:
        scale = float(units)
    fmt = f"{{:.{precision}g}}"
    chan_of_point = []
    order_of_point = []
    for j in range(sk.n_joints):
        sl = sk.dof_slices[j]
        dofs = list(range(sl.start, sl.stop))
        trans = [n for n in dofs if sk.dof_kind[n] == TRANSLATION]
        rots = [n for n in dofs if sk.dof_kind[n] == ROTATION]
        order_of_point.append(trans + rots)
        chan_of_point.append([_channel_name(sk, n) for n in trans + rots])
    out = ["HIERARCHY"]

    def emit(j, depth):
        ind = "\t" * depth
        leaf = not sk.children[j]
        if j == 0:
            out.append(f"ROOT {sk.joint_names[j]}")
        elif leaf and not chan_of_point[j]:
            out.append(f"{ind}End Site")
        else:
            out.append(f"{ind}JOINT {sk.joint_names[j]}")
        out.append(f"{ind}{{")
        off = " ".join(fmt.format(v / scale) for v in sk.offsets[j])
        out.append(f"{ind}\tOFFSET {off}")
        if not (leaf and not chan_of_point[j]) or j == 0:
            out.append(f"{ind}\tCHANNELS {len(chan_of_point[j])} " + " ".join(chan_of_point[j]))
        for c in sk.children[j]:
            emit(c, depth + 1)
        out.append(f"{ind}}}")

    emit(0, 0)
    # BVH lists children depth-first: our points are topologically but not
    # necessarily depth-first ordered, so the frame values follow the file.
    written = []

    def walk(j):
        leaf = not sk.children[j]
        if not (leaf and not chan_of_point[j]) or j == 0:
            written.extend(order_of_point[j])
        for c in sk.children[j]:
            walk(c)

    walk(0)
    values = motion.theta[:, written].copy()
    kinds = sk.dof_kind[written]
    values[:, kinds == ROTATION] = np.rad2deg(values[:, kinds == ROTATION])
    values[:, kinds == TRANSLATION] /= scale
    out.append("MOTION")
    out.append(f"Frames: {motion.n_frames}")
    out.append(f"Frame Time: {motion.frame_time:.9g}")
    for row in values:
        out.append(" ".join(fmt.format(v) for v in row))
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="\n") as fh:
            fh.write("\n".join(out) + "\n")
