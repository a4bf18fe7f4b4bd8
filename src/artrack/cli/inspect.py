"""``artrack inspect FILE.bvh``: what artrack reads in a BVH file, and how it maps onto the tracking model.

Prints the skeleton tree (channels and bone lengths in metres), the detected
unit with its confidence and what it was measured from, the up axis, the
frame rate and count, any warning the reader gave, and the mapping of the
tracking model's points onto the file's joints (which joint each point comes
from, by alias, by the user's ``--joint-map`` or synthesised), with the
reason when the tracking model cannot be built. ``--json`` prints the same
as one JSON object.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import typer

from ._common import dumps, load_joint_map, user_errors
from ._text import MESSAGE_LIMIT, PATH_LIMIT, safe
from ._options import INPUT, OUTPUT, argument, joint_map_option, option, scale_units_option

#: joints listed in the text tree before it is cut short
TREE_LINES = 400


def inspect_report(path, joint_map: dict | None = None, scale_units=None, strict: bool = False) -> dict:
    """Everything ``artrack inspect`` shows, as JSON-ready data."""
    import numpy as np

    from ..core.humans import tracking_skeleton
    from ..core.joint_map import MAPPED_POINTS, map_joints
    from ..errors import ArtrackError, BVHWarning
    from ..io.bvh import read_bvh
    from ..io.bvh_units import detect_up_axis, guess_units

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", BVHWarning)
        motion = read_bvh(path, scale=scale_units, strict=strict, joint_map=joint_map)
    sk = motion.skeleton
    pos = motion.positions(backend="numpy" if sk.n_joints > 2000 else "numba")
    depth = np.zeros(sk.n_joints, dtype=int)
    for j in range(1, sk.n_joints):
        depth[j] = depth[sk.parents[j]] + 1
    bone = np.linalg.norm(pos[0] - pos[0][np.maximum(sk.parents, 0)], axis=1)
    tree = []
    for j, name in enumerate(sk.joint_names):
        sl = sk.dof_slices[j]
        parent = None if j == 0 else sk.joint_names[sk.parents[j]]
        # the reader names End Sites <parent>_end (_end2, ... ; "_" added against a clash)
        end_site = (parent is not None and not sk.children[j] and sl.stop == sl.start
                    and re.fullmatch(re.escape(parent) + r"_end\d*_*", name) is not None)
        tree.append({"name": name, "parent": parent, "depth": int(depth[j]),
                     "channels": list(motion.channel_names[sl]) if motion.channel_names else [],
                     "length_m": float(bone[j]), "end_site": end_site})
    mapping = map_joints(sk.joint_names, motion.joint_map, parents=sk.parents)
    sample = np.unique(np.linspace(0, motion.n_frames - 1, min(motion.n_frames, 8)).astype(int))
    up_axis, up_basis = detect_up_axis(sk.joint_names, pos[sample] / motion.scale, mapping)
    units = {"unit": motion.units, "metres_per_unit": motion.scale, "confidence": motion.units_confidence,
             "given": scale_units is not None}
    try:
        g = guess_units(sk.joint_names, sk.parents, pos[0] / motion.scale, mapping)
        units.update(detected=g.unit, detected_confidence=g.confidence, body=g.body, height_m=g.height_m,
                     measured_from=list(g.basis), posterior=g.posterior)
    except ArtrackError as exc:
        units.update(detected=None, note=str(exc))
    model = {"complete": mapping.complete, "missing": mapping.missing}
    points = {}
    built = None
    if mapping.complete:
        try:
            built = tracking_skeleton(motion)
            model["built"] = True
        except ArtrackError as exc:
            model.update(built=False, error=str(exc))
    else:
        model.update(built=False, error=str(mapping.error(sk.name)))
    truth = dict(zip(built.joint_names, built.ground_truth)) if built is not None else {}
    for p in MAPPED_POINTS:
        entry = {"joint": mapping.joints[p], "how": mapping.how[p]}
        if p in mapping.synthesised:
            entry["from"] = list(mapping.synthesised[p])
            if p in truth:
                entry["recipe"] = truth[p]
            if p == "head" and built is not None:  # along the neck, this far beyond it (the model's head bone)
                entry["length_m"] = round(float(np.linalg.norm(built.offsets[built.index("head")])), 4)
        points[p] = entry
    return {
        "file": str(path), "joints": sk.n_joints, "dof": sk.n_dof, "frames": motion.n_frames,
        "frame_time_s": motion.frame_time, "frame_rate_hz": motion.frame_rate,
        "duration_s": motion.n_frames * motion.frame_time, "units": units,
        "up_axis": {"axis": motion.up_axis, "measured_from": up_basis if up_axis == motion.up_axis else "",
                    "tracker_convention": "Y"},
        "warnings": [str(w.message) for w in caught if issubclass(w.category, BVHWarning)],
        "tree": tree, "mapping": points, "tracking_model": model,
    }


def _print(report: dict) -> None:
    """The report as text. Every name, path and message in it comes from the file (or its path): each goes
    through :func:`~artrack.cli._text.safe`, so a joint named ``ESC ] 0 ; ... BEL`` prints as that text."""
    echo = typer.echo
    echo(f"{safe(report['file'], PATH_LIMIT)}: {report['joints']} joints, {report['dof']} channels, "
         f"{report['frames']} frames at {report['frame_rate_hz']:.4g} Hz ({report['duration_s']:.2f} s)")
    u = report["units"]
    how = "given" if u["given"] else "detected"
    line = (f"units: {safe(u['unit'])} ({u['metres_per_unit']:.6g} m per unit), {how}, "
            f"confidence {u['confidence']:.2f}")
    if u.get("detected") is not None:
        line += (f"; the body looks like {'an' if u['body'] == 'adult' else 'a'} {safe(u['body'])} "
                 f"{u['height_m']:.2f} m tall, from {', '.join(safe(n) for n in u['measured_from'])}")
    echo(line)
    if not u["given"] and u["confidence"] < 0.6:
        echo("  the file cannot tell its unit: give --scale-units (m, cm, mm, inch, cmu or metres per unit)")
    up = report["up_axis"]
    echo(f"up axis: {safe(up['axis'])}" + (f" (from {safe(up['measured_from'], MESSAGE_LIMIT)})"
                                           if up["measured_from"] else "")
         + ("" if up["axis"] == "Y" else "; turned to Y up for the tracker"))
    for w in report["warnings"]:
        echo(f"warning: {safe(w, MESSAGE_LIMIT)}")
    echo("skeleton:")
    for k, j in enumerate(report["tree"]):
        if k == TREE_LINES:
            echo(f"  ... {len(report['tree']) - TREE_LINES} more joints")
            break
        chans = " ".join(safe(c).replace("rotation", "r").replace("position", "p") for c in j["channels"])
        label = "(End Site)" if j["end_site"] else f"[{chans}]" if chans else "[no channels]"
        bone = "" if j["parent"] is None else f", {100 * j['length_m']:.1f} cm from {safe(j['parent'])}"
        echo(f"  {'  ' * min(j['depth'], 40)}{safe(j['name'])} {label}{bone}")
    echo("tracking model:")
    for p, e in report["mapping"].items():
        if e["how"] == "synthesised" and p == "head":
            src = (f"synthesised along the neck ({safe(e['from'][0])} -> {safe(e['from'][1])})"
                   + (f", {e['length_m']:.2f} m beyond it" if "length_m" in e else ""))
        elif e["how"] == "synthesised":
            src = (f"synthesised on {safe(e['from'][0])} -> {safe(e['from'][1])}"
                   + (f" ({safe(e['recipe'], MESSAGE_LIMIT)})" if "recipe" in e else ""))
        elif e["how"] == "missing":
            src = "MISSING"
        else:
            src = f"{safe(e['joint'])} ({safe(e['how'])})"
        echo(f"  {p:<11} <- {src}")
    m = report["tracking_model"]
    echo("  built" if m["built"] else f"  cannot be built: {safe(m['error'], MESSAGE_LIMIT)}")


def register(app: typer.Typer) -> None:
    @app.command("inspect")
    def inspect(
        bvh: Path = argument(..., help="A BVH file."),
        joint_map: Path | None = joint_map_option(),
        scale_units: str | None = scale_units_option(),
        strict: bool = option(False, "--strict", panel=INPUT,
                              help="Frame lines beyond the declared count are errors (not warnings)."),
        json_output: bool = option(False, "--json", panel=OUTPUT, help="Print JSON instead of text."),
    ):
        """Show a BVH file's skeleton, units, up axis, frames and its mapping onto the tracking model."""
        with user_errors():
            report = inspect_report(bvh, load_joint_map(joint_map), scale_units, strict)
        if json_output:
            typer.echo(dumps(report))
        else:
            _print(report)
