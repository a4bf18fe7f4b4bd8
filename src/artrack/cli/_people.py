"""``artrack track --person``: which of several people in the clouds is tracked, and the line that says so."""

from __future__ import annotations

from ..initialisation.people import parse_person
from ._options import INPUT, option, parsed_by

#: the default (the Python API's: ``track_points(person="largest")``)
DEFAULT_PERSON = "largest"


def person_option():
    return option(DEFAULT_PERSON, "--person", panel=INPUT, metavar="largest|nearest|N",
                  callback=parsed_by(parse_person),
                  help="With --points (or a --follow folder) and no --init: which person to track when the clouds "
                       "hold several: largest, nearest (to the camera, else to the clouds' origin) or N, the "
                       "index from the left as seen from the camera (0 = leftmost; fused clouds without a "
                       "camera: along x). The summary and metrics.json's people list them.")


def person_problem(person: str, points, init) -> str | None:
    """What is wrong with ``--person`` here: it chooses among the people of clouds tracked from the clouds
    alone (``--points`` without ``--init``), or None."""
    if person == DEFAULT_PERSON:
        return None
    if points is None:
        return "--person is for recorded point clouds (--points PATH): a BVH clip holds one person"
    if init is not None:
        return "--person is for --points without --init: --init gives the person and the start pose"
    return None


def people_line(metrics: dict) -> str | None:
    """"2 people in the clouds; tracking person 1 (largest, at x, y, z m)" and, with several, how to choose
    another; None when the run has no people report (a BVH clip, or --init)."""
    report = metrics.get("people")
    if not report or not report.get("people"):
        return None
    n, i = int(report["count"]), int(report["tracked"])
    x, y, z = report["people"][i]["centroid_m"]
    rule = {"largest": "largest", "nearest": "nearest", "index": "by index"}.get(report["rule"], report["rule"])
    line = (f"{n} {'person' if n == 1 else 'people'} in the clouds; tracking person {i} "
            f"({rule}, at {x:.2f}, {y:.2f}, {z:.2f} m)")
    if n > 1:
        others = ", ".join(f"{p['index']} at {p['centroid_m'][0]:.2f}, {p['centroid_m'][1]:.2f}, "
                           f"{p['centroid_m'][2]:.2f} m" for p in report["people"] if p["index"] != i)
        line += (f"; the others: {others} (numbered from the left, {report['order']}): choose with --person N, "
                 "--person nearest or --person largest")
    return line
