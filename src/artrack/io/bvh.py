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
* End Sites become points named ``<parent>_end`` (``_end2``, ... for a joint
  with several). Joint names may contain spaces (``Bip01 L Thigh``).
* Lengths are converted to metres, by an explicit ``scale`` (metres per file
  unit) or by detecting the unit from the body's proportions
  (:mod:`artrack.io.bvh_units`), with a confidence; the up axis is detected
  too (``Motion.up_axis``), the skeleton itself is left in the file's frame.

Lenient where other readers are: more frame lines than ``Frames:`` declares,
or trailing records that are not frames, give a :class:`BVHWarning` naming
the file and line and the declared frames are kept (``strict=True`` makes
them errors). Strict where it matters: every other defect — fewer frames than
declared, a JOINT without CHANNELS, ``End`` without ``Site``, duplicate joint
names, a root without children, a bone longer than 100 m once converted — is
a :class:`BVHError` naming the file and the line. The parser is iterative
(any nesting depth) and the frame block is parsed in one vectorised pass.
"""

from __future__ import annotations

import math
import os
import re
import warnings

import numpy as np

from ._files import atomic_path
from ._reading import read_input_bytes
from .bvh_units import UNITS, detect_scale, detect_up_axis, guess_units
from ..core.joint_map import map_joints
from ..core.motion import Motion
from ..core.skeleton import ROTATION, TRANSLATION, Skeleton, anthropometric_radii, default_bones
from ..errors import ArgumentError, ArtrackError, BVHError, BVHWarning

__all__ = ["BVHError", "BVHWarning", "Motion", "read_bvh", "write_bvh", "detect_scale", "UNITS",
           "parse_units"]

_CHANNELS = {
    "Xposition": (TRANSLATION, 0), "Yposition": (TRANSLATION, 1), "Zposition": (TRANSLATION, 2),
    "Xrotation": (ROTATION, 0), "Yrotation": (ROTATION, 1), "Zrotation": (ROTATION, 2),
}
#: a bone longer than this once converted to metres is not a body (nor a room): the file is broken
MAX_BONE_M = 100.0
#: position channels beyond this many metres from the origin are absurd
MAX_POSITION_M = 1e5
#: rotation channels beyond this many degrees (about 2,800 turns) are absurd
MAX_ROTATION_DEG = 1e6
#: the CHANNELS count a joint may declare
MAX_CHANNELS = 64


# --------------------------------------------------------------------------- reading
def _tokenize_hierarchy(path, lines):
    """Tokens (text, line number) up to the MOTION keyword; returns (tokens, index of the line after it)."""
    toks = []
    for no, line in enumerate(lines, start=1):
        parts = line.replace("{", " { ").replace("}", " } ").split()
        for k, t in enumerate(parts):
            if t.upper() == "MOTION":
                if k + 1 < len(parts):
                    raise BVHError(path, no, f"unexpected {parts[k + 1]!r} after MOTION on the same line")
                return toks, no
            toks.append((t, no))
    raise BVHError(path, max(len(lines), 1), "no MOTION section: the file ends inside the HIERARCHY "
                                             "(truncated file?)")


def _float(path, tok, line, what):
    try:
        v = float(tok)
    except ValueError:
        raise BVHError(path, line, f"{what}: expected a number, got {tok!r}") from None
    if not math.isfinite(v):
        raise BVHError(path, line, f"{what}: non-finite value {tok!r}")
    return v


def _parse_hierarchy(path, toks):
    """The joints, depth-first: dicts (name, parent, offset, channels, end, line, offset_line).

    Iterative: an explicit stack of open joints, so any nesting depth parses.
    """
    n_tok = len(toks)
    pos = 0
    last_line = toks[-1][1] if toks else 1

    def take(what):
        nonlocal pos
        if pos >= n_tok:
            raise BVHError(path, last_line, f"the HIERARCHY ends before {what} (truncated file?)")
        tok, line = toks[pos]
        pos += 1
        return tok, line

    def name_after(keyword_line, what):
        nonlocal pos
        parts = []
        while pos < n_tok and toks[pos][1] == keyword_line and toks[pos][0] != "{":
            parts.append(toks[pos][0])
            pos += 1
        if not parts:
            raise BVHError(path, keyword_line, f"{what} without a name")
        return " ".join(parts)

    def open_brace(name):
        tok, line = take(f"the '{{' of {name!r}")
        if tok != "{":
            raise BVHError(path, line, f"expected '{{' to open {name!r}, got {tok!r}")

    tok, line = take("HIERARCHY")
    if tok.upper() != "HIERARCHY":
        raise BVHError(path, line, f"a BVH file must start with HIERARCHY, got {tok!r}")
    tok, line = take("ROOT")
    if tok.upper() != "ROOT":
        raise BVHError(path, line, f"expected ROOT, got {tok!r}")
    joints = []
    seen = {}
    end_count = {}

    def new_joint(name, parent, is_end, line):
        if is_end:
            base = f"{joints[parent]['name']}_end"
            k = end_count.get(parent, 0) + 1
            end_count[parent] = k
            name = base if k == 1 else f"{base}{k}"  # provisional: see the renaming below
        elif name in seen:
            raise BVHError(path, line, f"duplicate joint name {name!r} (first defined on line {seen[name]})")
        else:
            seen[name] = line
        joints.append(dict(name=name, parent=parent, offset=None, channels=None, end=is_end, line=line,
                           offset_line=line, n_children=0))
        if parent >= 0:
            joints[parent]["n_children"] += 1
        return len(joints) - 1

    root_name = name_after(line, "ROOT")
    stack = [new_joint(root_name, -1, False, line)]
    open_brace(root_name)
    while stack:
        j = joints[stack[-1]]
        tok, tline = take(f"the '}}' closing {j['name']!r}")
        key = tok.upper()
        if key == "OFFSET":
            if j["offset"] is not None:
                raise BVHError(path, tline, f"joint {j['name']!r} has a second OFFSET")
            vals = [take(f"the OFFSET of {j['name']!r}") for _ in range(3)]
            j["offset"] = [_float(path, t, ln, "OFFSET") for t, ln in vals]
            j["offset_line"] = tline
        elif key == "CHANNELS":
            if j["end"]:
                raise BVHError(path, tline, "an End Site cannot have CHANNELS")
            if j["channels"] is not None:
                raise BVHError(path, tline, f"joint {j['name']!r} has a second CHANNELS line")
            ntok, nline = take(f"the CHANNELS count of {j['name']!r}")
            try:
                n = int(ntok)
            except ValueError:
                raise BVHError(path, nline, f"CHANNELS count must be an integer, got {ntok!r}") from None
            if n < 0 or n > MAX_CHANNELS:
                raise BVHError(path, nline, f"implausible CHANNELS count {n}")
            chans = []
            for _ in range(n):
                ctok, cline = take(f"the channels of {j['name']!r}")
                if ctok not in _CHANNELS:
                    fixed = ctok[:1].upper() + ctok[1:].lower()  # accept any capitalisation
                    if fixed not in _CHANNELS:
                        raise BVHError(path, cline, f"unknown channel name {ctok!r} for joint {j['name']!r}")
                    ctok = fixed
                chans.append(ctok)
            if len(set(chans)) != len(chans):
                raise BVHError(path, nline, f"repeated channel in {chans} for joint {j['name']!r}")
            j["channels"] = chans
        elif key == "JOINT":
            if j["end"]:
                raise BVHError(path, tline, "an End Site cannot have children")
            name = name_after(tline, "JOINT")
            stack.append(new_joint(name, stack[-1], False, tline))
            open_brace(name)
        elif key == "END":
            if j["end"]:
                raise BVHError(path, tline, "an End Site cannot have children")
            site, sline = take("'Site' after 'End'")
            if site.upper() != "SITE":
                raise BVHError(path, sline, f"'End' without 'Site' (got {site!r}) in joint {j['name']!r}")
            stack.append(new_joint(None, stack[-1], True, tline))
            open_brace(joints[-1]["name"])
        elif key == "}":
            if j["offset"] is None:
                raise BVHError(path, j["line"], f"joint {j['name']!r} has no OFFSET")
            if not j["end"] and j["channels"] is None:
                raise BVHError(path, j["line"], f"joint {j['name']!r} has no CHANNELS line "
                                                f"(write 'CHANNELS 0' for a joint that does not move)")
            stack.pop()
        elif key == "ROOT":
            raise BVHError(path, tline, f"ROOT inside joint {j['name']!r} (unclosed '{{' above?)")
        else:
            raise BVHError(path, tline, f"unexpected token {tok!r} in joint {j['name']!r}")
    if pos != n_tok:
        tok, line = toks[pos]
        raise BVHError(path, line, f"unexpected {tok!r} after the root joint (only one ROOT is supported)")
    if joints[0]["n_children"] == 0:
        raise BVHError(path, joints[0]["line"], f"the root {joints[0]['name']!r} has no children (no JOINT, "
                                                f"no End Site): there is no skeleton")
    # an End Site's name must not take a real joint's, wherever in the file that joint comes
    taken = set(seen)
    for j in joints:
        if j["end"]:
            while j["name"] in taken:
                j["name"] += "_"
            taken.add(j["name"])
    return joints


def _header(path, lines, i, pattern, what):
    while i < len(lines) and not lines[i].strip():
        i += 1
    if i >= len(lines):
        raise BVHError(path, max(len(lines), 1), f"missing '{what}' line after MOTION (truncated file?)")
    m = re.match(pattern, lines[i], re.I)
    if not m:
        raise BVHError(path, i + 1, f"expected '{what} <value>', got {lines[i].strip()[:80]!r}")
    return m.group(1), i


def _parse_motion(path, lines, start, n_channels, strict):
    """The frames after the MOTION line (0-based index ``start`` of the line after it).

    Returns ``(data (T, C), frame_time, first, frames)``: ``first + frames[k]`` is the
    0-based line of frame k (for error messages).
    """
    count, i = _header(path, lines, start, r"\s*Frames\s*:\s*(\S+)\s*$", "Frames:")
    try:
        n_frames = int(count)
    except ValueError:
        raise BVHError(path, i + 1, f"frame count must be an integer, got {count!r}") from None
    if n_frames < 0:
        raise BVHError(path, i + 1, f"negative frame count {n_frames}")
    ft, i = _header(path, lines, i + 1, r"\s*Frame\s+Time\s*:\s*(\S+)\s*$", "Frame Time:")
    frame_time = _float(path, ft, i + 1, "Frame Time")
    if frame_time <= 0:
        raise BVHError(path, i + 1, f"Frame Time must be positive, got {frame_time}")
    first = i + 1
    rest = lines[first:]
    rows = [k for k, line in enumerate(rest) if line and not line.isspace()]  # relative to `first`
    if n_channels == 0:
        rows = []
    if len(rows) < n_frames:
        raise BVHError(path, max(len(lines), 1), f"'Frames:' declares {n_frames} frames but the file has "
                                                 f"{len(rows)} frame lines (truncated file?)")
    frames, extra = np.array(rows[:n_frames], dtype=np.int64), rows[n_frames:]
    if extra:
        line = first + extra[0] + 1
        full = sum(len(rest[r].split()) == n_channels for r in extra)
        what = (f"more frame lines than the {n_frames} declared by 'Frames:': {len(extra)} line(s) after them "
                f"({full} with one value per channel); the declared frames are kept")
        if strict:
            raise BVHError(path, line, f"{what} (strict reading)")
        warnings.warn(f"{path}:{line}: {what}", BVHWarning, stacklevel=3)
    if n_frames == 0 or n_channels == 0:
        return np.zeros((n_frames, n_channels)), frame_time, first, np.zeros(n_frames, dtype=np.int64)
    frame_lines = [rest[r] for r in frames]
    try:  # numpy's C parser reads every value at once
        data = np.loadtxt(frame_lines, dtype=np.float64, ndmin=2, comments=None)
        ok = data.shape == (n_frames, n_channels)
    except ValueError:
        ok = False
    if not ok:  # find the first bad line, as exactly as a reader by hand would
        for k, line in enumerate(frame_lines):
            parts = line.split()
            if len(parts) != n_channels:
                raise BVHError(path, first + int(frames[k]) + 1, f"frame {k} has {len(parts)} values, expected "
                                                                  f"{n_channels} (one per channel)")
            for tok in parts:
                try:
                    float(tok)
                except ValueError:
                    raise BVHError(path, first + int(frames[k]) + 1,
                                   f"frame {k}: non-numeric value {tok!r}") from None
        data = np.array(" ".join(frame_lines).split(), dtype=np.float64)  # numpy's parser is stricter than float()
    data = data.reshape(n_frames, n_channels)
    finite = np.isfinite(data)
    if not finite.all():
        k = int(np.flatnonzero(~finite.all(axis=1))[0])
        raise BVHError(path, first + int(frames[k]) + 1, f"frame {k}: non-finite value")
    return data, frame_time, first, frames


def parse_units(value) -> float:
    """Metres per file unit from a unit name of :data:`UNITS` or a positive number (``--scale-units``)."""
    if isinstance(value, str):
        if value in UNITS:
            return UNITS[value]
        try:
            value = float(value)
        except ValueError:
            raise ArgumentError(f"scale must be one of {sorted(UNITS)} or a number of metres per file unit, "
                                f"got {value!r}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"scale must be a number or a unit name, got {type(value).__name__}")
    scale = float(value)
    if not (scale > 0 and math.isfinite(scale)):
        raise ArgumentError(f"scale must be a positive number of metres per file unit, got {scale}")
    return scale


def read_bvh(path, scale: float | str | None = None, *, strict: bool = False,
             joint_map: dict | None = None) -> Motion:
    """Read a BVH file.

    Parameters
    ----------
    path : str or path-like
    scale : float or unit name, optional
        Metres per file unit (or a name of :data:`UNITS`). By default detected
        from the body's proportions (:func:`artrack.io.bvh_units.guess_units`);
        ``Motion.units`` and ``Motion.units_confidence`` report the choice,
        and a :class:`BVHWarning` says so where the file cannot tell.
    strict : bool
        Make the lenient cases (frame lines beyond the declared count) errors.
    joint_map : dict, optional
        ``{model point: joint name}`` kept on the motion for
        :func:`artrack.tracking_skeleton` (names the aliases do not know).

    Returns
    -------
    Motion with ``.skeleton`` (the file's full skeleton, in the file's frame),
    ``.theta`` (T, D), ``.frame_time``, ``.joint_names``, ``.up_axis``.
    """
    path = os.fspath(path)
    if scale is not None:
        scale = parse_units(scale)
    try:  # a regular file only, never blocking, at most BVH_MAX_BYTES (artrack.io._reading)
        raw = read_input_bytes(path, "bvh", error=BVHError)
    except OSError as exc:
        raise BVHError(path, None, f"cannot read file: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    lines = text.splitlines()  # LF, CRLF and CR-only alike
    if not lines:
        raise BVHError(path, 1, "empty file")
    toks, motion_line = _tokenize_hierarchy(path, lines)
    joints = _parse_hierarchy(path, toks)
    n_channels = sum(len(j["channels"] or ()) for j in joints)
    data, frame_time, first, frames = _parse_motion(path, lines, motion_line, n_channels, strict)
    if data.shape[0] == 0:
        raise BVHError(path, motion_line, "the file has no frames")
    try:
        return _build_motion(path, joints, data, frame_time, scale, joint_map, first, frames)
    except BVHError:
        raise
    except ArtrackError as exc:  # a skeleton the file describes but artrack cannot hold
        raise BVHError(path, None, str(exc)) from None


def _build_motion(path, joints, data, frame_time, scale, joint_map, first, frames):
    J = len(joints)
    parents = np.array([j["parent"] for j in joints])
    file_offsets = np.array([j["offset"] for j in joints], dtype=float)
    dof_joint, dof_kind, dof_axis, dof_names, channel_names = [], [], [], [], []
    offsets = file_offsets.copy()
    types = []
    for index, j in enumerate(joints):
        nrot = ntr = 0
        for ch in j["channels"] or ():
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
    rot = np.array(dof_kind, dtype=np.int64).reshape(-1) == ROTATION
    tr = ~rot
    if rot.any():
        big = np.abs(data[:, rot]).max(axis=1) > MAX_ROTATION_DEG
        if big.any():
            k = int(np.flatnonzero(big)[0])
            raise BVHError(path, first + int(frames[k]) + 1, f"frame {k}: a rotation beyond "
                                                              f"{MAX_ROTATION_DEG:g} degrees")
    theta = data.copy()
    theta[:, rot] = np.deg2rad(theta[:, rot])
    from ..core.kinematics import forward_kinematics

    probe = Skeleton(**structure, offsets=offsets, bones=np.zeros((0, 2)), radii=np.zeros(0), name="probe")
    n = len(theta)
    sample = np.unique(np.linspace(0, n - 1, min(n, 8)).astype(int))
    with np.errstate(all="ignore"):
        probe_pos = forward_kinematics(probe, theta[sample], backend="numpy")  # file units
    mapping = map_joints(names)
    if scale is None:
        try:
            guess = guess_units(names, parents, probe_pos[0], mapping)
        except ArgumentError as exc:
            raise BVHError(path, joints[0]["line"], f"{exc}") from None
        scale, units, confidence = guess.scale, guess.unit, guess.confidence
        if not guess.can_tell:
            warnings.warn(f"{path}: cannot tell the length unit from the skeleton (best guess {units!r}, "
                          f"confidence {confidence:.2f}, from {', '.join(guess.basis)}); pass scale= "
                          f"(--scale-units on the command line) with metres per file unit or one of "
                          f"{sorted(UNITS)}", BVHWarning, stacklevel=3)
    else:
        units = next((k for k, v in UNITS.items() if abs(v - scale) < 1e-12 * v), f"{scale:g} m")
        confidence = 1.0
    with np.errstate(over="ignore", invalid="ignore"):
        lengths = np.linalg.norm(file_offsets, axis=1) * scale
    if np.any(~(lengths <= MAX_BONE_M)):
        k = int(np.flatnonzero(~(lengths <= MAX_BONE_M))[0])
        raise BVHError(path, joints[k]["offset_line"], f"the bone into {names[k]!r} is {lengths[k]:.3g} m long "
                                                       f"in {units} (over {MAX_BONE_M:g} m): absurd offsets, "
                                                       f"or the wrong unit (give scale=)")
    if tr.any():
        far = np.abs(data[:, tr]).max(axis=1) * scale > MAX_POSITION_M
        if far.any():
            k = int(np.flatnonzero(far)[0])
            raise BVHError(path, first + int(frames[k]) + 1, f"frame {k}: a position beyond "
                                                              f"{MAX_POSITION_M:g} m in {units}")
    up_axis, _ = detect_up_axis(names, probe_pos, mapping)
    theta[:, tr] *= scale
    rest_offsets = file_offsets * scale  # bones are the non-zero OFFSETs, whatever the channels say
    bones = default_bones(parents, rest_offsets)
    radii = anthropometric_radii(np.linalg.norm(rest_offsets[bones[:, 1]], axis=1), names, bones)
    skeleton = Skeleton(**structure, offsets=offsets * scale, bones=bones, radii=radii,
                        name=os.path.splitext(os.path.basename(path))[0])
    return Motion(skeleton, theta, frame_time, scale, units, path, tuple(channel_names), up_axis,
                  float(confidence), joint_map)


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
    angles in degrees. Leaves without DoFs named as :func:`read_bvh` names End
    Sites (``<parent>_end``) become End Sites, other leaves JOINTs with
    ``CHANNELS 0``; every other point is a JOINT listing its translation
    channels first, then its rotations in order. Reading the file back gives
    the same joint names, channels and positions (to ``precision``
    significant digits); the output opens in other readers (bvhio, tested).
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
        scale = parse_units(units)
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
    # a leaf without DoFs is an End Site when it bears the name the reader would give it
    # (<parent>_end, <parent>_end2, ... in order), otherwise a JOINT with CHANNELS 0: reading
    # the file back gives the same names
    end_site = [False] * sk.n_joints
    ends_of = {}
    for j in range(1, sk.n_joints):
        if sk.children[j] or chan_of_point[j]:
            continue
        p = int(sk.parents[j])
        k = ends_of.get(p, 0) + 1
        if sk.joint_names[j] == f"{sk.joint_names[p]}_end" + ("" if k == 1 else str(k)):
            end_site[j] = True
            ends_of[p] = k

    # iteratively: a deep chain must not hit the recursion limit
    stack = [(0, 0, False)]
    emitted = []
    while stack:
        j, depth, closing = stack.pop()
        ind = "\t" * depth
        if closing:
            emitted.append(f"{ind}}}")
            continue
        if j == 0:
            emitted.append(f"ROOT {sk.joint_names[j]}")
        elif end_site[j]:
            emitted.append(f"{ind}End Site")
        else:
            emitted.append(f"{ind}JOINT {sk.joint_names[j]}")
        emitted.append(f"{ind}{{")
        emitted.append(f"{ind}\tOFFSET " + " ".join(fmt.format(v / scale) for v in sk.offsets[j]))
        if not end_site[j]:
            emitted.append(f"{ind}\tCHANNELS {' '.join([str(len(chan_of_point[j]))] + chan_of_point[j])}")
        stack.append((j, depth, True))
        stack.extend((c, depth + 1, False) for c in reversed(sk.children[j]))
    out.extend(emitted)
    # BVH lists children depth-first: our points are topologically but not
    # necessarily depth-first ordered, so the frame values follow the file.
    written = []
    stack = [0]
    while stack:
        j = stack.pop()
        written.extend(order_of_point[j])
        stack.extend(reversed(sk.children[j]))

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
