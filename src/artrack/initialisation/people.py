"""Several people in the clouds: how many there are, which one is tracked, and that one's points only.

:func:`artrack.initialisation.person.find_people` gives every person-sized cluster of a frame; this module
chooses one and keeps to it. Units: metres; the canonical frame (+Y up) unless said otherwise.

1. **Which person** (:func:`choose_person`, ``person=``; ``artrack track --person``):

   - ``"largest"`` (the default): the cluster with the most cells of the 3 cm voxel grid, the one a start
     from the clouds always took (a lone person's result is what it was before there was a choice);
   - ``"nearest"``: the person whose centroid is nearest to the camera centre, or to the origin of the input
     frame when the clouds carry no camera (a camera's own frame has its origin at the camera);
   - an index ``N`` (or ``"N"``, ``"left-N"``), counted from 0 **from the left**. With a camera centre, "left"
     is as seen from the camera, looking horizontally at the people's mean centroid: the people are sorted
     by increasing coordinate along the viewer's right, ``r = d × up`` (``d`` the horizontal viewing
     direction), which for clouds in a camera's own frame (x right, y down, z forward) is increasing x of
     the image. Fused clouds have no camera: the people are sorted along the canonical frame's x axis
     (the input's x for Y-up and Z-up data).

   The people are numbered the same way in every report (``metrics.json``'s ``people``), so that
   ``--person N`` names what the report listed.
2. **Through the start's frames** (:func:`people_in_start`): the rule chooses in frame 0; in each later frame
   the person-sized cluster horizontally nearest to the previous frame's choice is the same person.
3. **After the start** (:class:`PersonGate`): each frame's points go to the filter and to the fit measure
   only when they are the tracked person's. Every person is followed by a horizontal centre (two steps of
   Lloyd's k-means a frame from the previous centres: each centre moves to the median of the points nearer
   to it than to any other centre and within :data:`GATE_RADIUS`); when points lie farther than
   :data:`GATE_RADIUS` from every centre, the frame's clusters are judged, and a person-sized one standing on
   the floor farther than :data:`NEW_PERSON_DISTANCE` from every centre is a person who came in and gets a
   centre (a lone person's frames cost two Lloyd steps, no clustering); a centre (not the tracked one) with no points left is a person who went out. The points nearer
   to another person's centre than to the tracked one's are dropped (two people touching are cut along the
   bisector of their centres). With one person in view the cloud is returned as it was given, untouched.
"""

from __future__ import annotations

import numpy as np

from ..errors import ArgumentError, short
from .person import MIN_POINTS, PERSON_WIDTH, PersonNotFoundError, _not_found, find_people

__all__ = ["PERSON_RULES", "GATE_RADIUS", "NEW_PERSON_DISTANCE", "parse_person", "from_left", "choose_person",
           "people_in_start", "PersonGate", "person_gate", "people_report"]

#: the named rules of ``person=`` (an index from the left is the other kind)
PERSON_RULES = ("largest", "nearest")
#: a person's points lie within this horizontal distance (m) of their centre (half the widest span, arms out)
GATE_RADIUS = PERSON_WIDTH / 2
#: a person-sized cluster this far (m, horizontally) from every person followed is someone who came in
NEW_PERSON_DISTANCE = 0.6
#: ... and stands on the floor: its lowest points within this height (m) of it (a raised arm cut off from
#: its body by the voxel grid is no newcomer)
NEWCOMER_FOOT = 0.5


def parse_person(value) -> str | int:
    """``"largest"``, ``"nearest"`` or an index from the left (int ≥ 0) of ``value`` ("largest", "nearest",
    N, "N" or "left-N"); :class:`~artrack.errors.ArgumentError` naming ``--person`` otherwise."""
    if isinstance(value, (bool, np.bool_)):
        raise ArgumentError(f"--person takes largest, nearest or an index from the left (0, 1, ...), got {value!r}")
    if isinstance(value, (int, np.integer)):
        index = int(value)
    else:
        text = str(value).strip().lower()
        if text in PERSON_RULES:
            return text
        digits = text[len("left-"):] if text.startswith("left-") else text
        if not digits.isdigit():
            raise ArgumentError(f"--person takes largest, nearest or an index from the left (0, 1, ... or "
                                f"left-0, left-1, ...), got {short(value)}")
        index = int(digits)
    if index < 0:
        raise ArgumentError(f"--person: an index from the left counts from 0, got {index}")
    return index


def _centroids(people) -> np.ndarray:
    return np.array([p.centroid for p in people], dtype=np.float64).reshape(-1, 3)


def from_left(people, camera_centre=None) -> list:
    """The indices of ``people`` (a list of :class:`~.person.Person`, canonical frame) from the left (see the
    module docstring): as seen from ``camera_centre`` (3,) canonical, or along +x with no camera."""
    c = _centroids(people)
    if len(c) == 0:
        return []
    key = c[:, 0]
    if camera_centre is not None:
        d = c.mean(axis=0) - np.asarray(camera_centre, float).reshape(3)
        d[1] = 0.0
        n = np.linalg.norm(d)
        if n > 1e-6:  # a camera straight above the people has no left: +x then
            right = np.cross(d / n, (0.0, 1.0, 0.0))
            key = c @ right
    return [int(i) for i in np.argsort(key, kind="stable")]


def choose_person(people, person="largest", camera_centre=None) -> int:
    """The index into ``people`` (as :func:`~.person.find_people` lists them: largest first) of the person
    ``person`` names (:func:`parse_person`'s values); ``camera_centre`` (3,) canonical or None.

    An index beyond the people found is an :class:`~artrack.errors.ArgumentError` naming ``--person``."""
    rule = parse_person(person)
    if not people:
        raise ArgumentError("--person: the clouds hold no person")
    if rule == "largest":
        return int(np.argmax([p.count for p in people]))
    if rule == "nearest":
        origin = np.zeros(3) if camera_centre is None else np.asarray(camera_centre, float).reshape(3)
        return int(np.argmin(np.linalg.norm(_centroids(people) - origin, axis=1)))
    order = from_left(people, camera_centre)
    if rule >= len(order):
        held = f"{len(order)} {'person' if len(order) == 1 else 'people'}"
        raise ArgumentError(f"--person {rule}: person {rule} asked for; the clouds hold {held} (numbered 0 to "
                            f"{len(order) - 1} from the left)")
    return order[rule]


def _horizontal_nearest(people, point) -> int:
    c = _centroids(people)
    return int(np.argmin(np.linalg.norm(c[:, [0, 2]] - np.asarray(point, float)[[0, 2]], axis=1)))


def people_in_start(frames, floor_height, where: str, *, person="largest", camera_centre=None,
                    rotation=None):
    """The chosen person's points in each of the start's ``frames`` (canonical, (K_t, 3) each) and a report.

    ``camera_centre``: (3,) canonical or None; ``rotation`` (3, 3) canonical-from-input (the report's
    centroids are in the input frame; None: the identity). Returns ``(points per frame, info)`` with
    ``info = {"clusters": frame 0's clusters judged, "people": report}``; the report (JSON-ready) holds
    ``count``, ``tracked`` (index from the left), ``rule`` ("largest", "nearest" or "index"), ``order`` (how
    "from the left" was taken) and ``people``: for each person from the left its ``index``, ``centroid_m``
    (input frame), ``points`` (voxel cells) and ``height_m``. Raises
    :class:`~.person.PersonNotFoundError` naming the frame when a frame holds no person.
    """
    R = np.eye(3) if rotation is None else np.asarray(rotation, float)
    rule = parse_person(person)
    chosen, info, previous = [], None, None
    for t, P in enumerate(frames):
        here = f"{where} (frame {t})"
        people, judged = find_people(P, floor_height, here)
        if not people:
            raise _not_found(here, judged)
        if t == 0:
            i = choose_person(people, rule, camera_centre)
            order = from_left(people, camera_centre)
            info = {"clusters": judged, "people": _report(people, order, order.index(i), rule, camera_centre, R)}
        else:
            i = _horizontal_nearest(people, previous)
        previous = people[i].centroid
        chosen.append(people[i].points)
    return chosen, info


def _report(people, order, tracked, rule, camera_centre, R) -> dict:
    return {"count": len(people), "tracked": int(tracked),
            "rule": rule if isinstance(rule, str) else "index",
            "order": ("from the left as seen from the camera" if camera_centre is not None
                      else "along the canonical frame's x axis (no camera)"),
            "people": [{"index": k, "centroid_m": [round(float(v), 4) for v in R.T @ people[i].centroid],
                        "points": people[i].count, "height_m": round(float(people[i].height_m), 3)}
                       for k, i in enumerate(order)]}


class PersonGate:
    """The tracked person's points of each frame, the other people's dropped (see the module docstring).

    Call it on each frame in turn, ``gate(cloud) -> cloud`` (input frame, (K, 3) metres): the rows kept (the
    floor's and non-finite rows among them: the tracker's :meth:`~.start.Initialisation.canonical_points`
    drops those), or ``cloud`` itself, untouched, while one person is in view.

    ``rotation`` (3, 3) canonical-from-input, ``floor_height`` (m, canonical) or None, ``centres`` (n, 3) the
    people's centroids in the canonical frame at the first frame the gate sees, ``tracked`` the index of the
    tracked one among them. :attr:`gated` counts the frames whose points were cut, :attr:`joined` the people
    who came in.
    """

    def __init__(self, rotation, floor_height, centres, tracked: int):
        self.rotation = np.asarray(rotation, float)
        self.floor_height = None if floor_height is None else float(floor_height)
        self.centres = np.asarray(centres, float).reshape(-1, 3)[:, [0, 2]].copy()
        if not 0 <= int(tracked) < len(self.centres):
            raise ValueError(f"tracked must index the {len(self.centres)} centres, got {tracked}")
        self.tracked = int(tracked)
        self.gated = 0
        self.joined = 0

    @property
    def centre(self) -> np.ndarray:
        """(2,): the tracked person's horizontal centre (canonical x, z), metres."""
        return self.centres[self.tracked].copy()

    def _follow(self, xz) -> None:
        """Two Lloyd steps from the previous centres; a centre other than the tracked one left with no points
        is dropped."""
        keep = np.ones(len(self.centres), bool)
        for _ in range(2):
            d = np.linalg.norm(xz[:, None, :] - self.centres[None, :, :], axis=2)
            near = np.argmin(d, axis=1)
            for k in range(len(self.centres)):
                mine = (near == k) & (d[:, k] < GATE_RADIUS)
                if mine.sum() >= MIN_POINTS // 2:
                    self.centres[k] = np.median(xz[mine], axis=0)
                    keep[k] = True
                else:
                    keep[k] = k == self.tracked
        if not keep.all():
            self.tracked = int(np.sum(keep[: self.tracked]))
            self.centres = self.centres[keep]

    def _newcomers(self, above) -> None:
        try:
            people, _ = find_people(above, self.floor_height)
        except PersonNotFoundError:
            return
        for p in people:
            if self.floor_height is not None and np.percentile(p.points[:, 1], 0.5) - self.floor_height > \
                    NEWCOMER_FOOT:
                continue
            xz = p.centroid[[0, 2]]
            if np.min(np.linalg.norm(self.centres - xz, axis=1)) > NEW_PERSON_DISTANCE:
                self.centres = np.vstack([self.centres, xz])
                self.joined += 1

    def __call__(self, cloud):
        P = np.asarray(cloud, dtype=np.float64).reshape(-1, 3)
        if len(P) == 0:
            return cloud
        C = P @ self.rotation.T
        above = np.all(np.isfinite(C), axis=1)
        if self.floor_height is not None:
            above &= C[:, 1] > self.floor_height + 0.02
        if above.sum() < MIN_POINTS:
            return cloud
        xz = C[above][:, [0, 2]]
        self._follow(xz)
        far = np.min(np.linalg.norm(xz[:, None, :] - self.centres[None, :, :], axis=2), axis=1) > GATE_RADIUS
        if far.sum() >= MIN_POINTS // 2:  # points nobody followed explains: someone may have come in
            self._newcomers(C[above])
        if len(self.centres) == 1:
            return cloud
        near = np.argmin(np.linalg.norm(xz[:, None, :] - self.centres[None, :, :], axis=2), axis=1)
        keep = ~above
        keep[above] = near == self.tracked
        if keep.all():
            return cloud
        self.gated += 1
        return P[keep]


def person_gate(init) -> PersonGate:
    """The :class:`PersonGate` of an :class:`~.start.Initialisation`: the people its start found in frame 0
    (``diagnostics["people"]``), or its root alone when it holds no such report."""
    R = np.asarray(init.rotation, float)
    report = (init.diagnostics or {}).get("people")
    if not report or not report.get("people"):
        return PersonGate(R, init.floor_height, (R @ np.asarray(init.root, float))[None], 0)
    centres = np.array([R @ np.asarray(p["centroid_m"], float) for p in report["people"]])
    return PersonGate(R, init.floor_height, centres, int(report["tracked"]))


def people_report(init, gate: PersonGate | None = None) -> dict | None:
    """``metrics.json``'s ``people``: the start's report (:func:`people_in_start`) and, given the ``gate``
    that followed the track, the frames whose other people's points were dropped and the people who came
    in."""
    report = (init.diagnostics or {}).get("people")
    if report is None:
        return None
    out = dict(report)
    if gate is not None:
        out["frames_cut"] = int(gate.gated)
        out["came_in"] = int(gate.joined)
    return out

