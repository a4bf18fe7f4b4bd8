"""Several simulated cameras where one cannot film the whole motion within a real sensor's range.

A real depth camera measures a body only up to a few metres away (:data:`SENSOR_RANGE_M`); a walk
longer than that is filmed by several cameras whose clouds are fused, as in a studio. :func:`place_cameras`
decides how many stand where, given the recorded positions (T, J, 3) of the subject:

* **auto** keeps today's single camera (:func:`artrack.simulation.framing.frame_path`: in front of the
  subject, or beside the path) whenever it sees every recorded point of every frame *and* every point is
  within :data:`SENSOR_RANGE_M` of it — so a clip of a person in place is filmed exactly as before. Otherwise
  it builds a **rig**: stations along the path's principal horizontal direction, each with a pair of cameras
  facing each other across the path (one each side, so the body is seen all round), looking horizontally
  at the path's centre line from a standoff ``D``. A station at ``c`` (along the path) films frame ``t`` when
  every point of the frame, padded by :data:`BODY_PAD_M` (the joints are inside the body surface), lies
  inside both cameras' images and within range of both: for each point that is an interval of ``c``, so a
  frame's stations form an interval, and the fewest stations that film every frame are the fewest points
  stabbing every frame's interval (sorted by right ends, placed greedily: exact). The standoff ``D`` is
  scanned from the nearest that fits the body's height in the image out to the range, and the smallest
  ``D`` with the fewest stations wins (nearer cameras see less depth noise).
* **N** (1 to :data:`MAX_CAMERAS`) forces N cameras: N = 1 today's single camera even beyond range (with an
  :class:`OutOfRangeWarning` naming the distance and the range); N > 1 ``ceil(N / 2)`` stations spread
  evenly along the subject's track, a pair at each (the last one alone on the first side when N is odd), at
  the standoff that films the most frames.

The rig assumes the path runs mostly along one direction (a walk); frames that no station can film (a
curved path, a subject too tall for the range) are named in the record's ``uncovered_frames`` and warned
about. A rig camera's cloud keeps only the points within range (what a real sensor returns): see
:func:`film`, which fuses the cameras' clouds into one of K points a frame.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..errors import ArgumentError
from .framing import frame_path, visible_fraction
from .sensor import StereoCamera, simulate_sequence, subsample

__all__ = ["SENSOR_RANGE_M", "MAX_CAMERAS", "BODY_PAD_M", "OutOfRangeWarning", "check_cameras", "place_cameras",
           "camera_distances", "seen_fraction", "film", "describe_cameras"]

#: Usable range (m) of a Kinect/RealSense-class depth camera. The Kinect v2 and the Azure Kinect's wide modes
#: are specified to about 4.5 m, and an Intel RealSense D4xx's depth error (which grows as the square of the
#: depth) passes the radius of a forearm at about that distance; beyond it a body's points are too sparse and
#: too noisy to track a limb by. A simulated camera is kept within it so the simulation does not ask more of
#: a sensor than a real one gives.
SENSOR_RANGE_M = 4.5

#: The most cameras ``--cameras`` takes (a studio's count; more only multiplies the simulation's cost).
MAX_CAMERAS = 8

#: How far (m) a body's surface reaches beyond its recorded joint points (a hand's and the head's ends, a
#: limb's radius): the margin a rig camera keeps in its image around the joints.
BODY_PAD_M = 0.15

_UP = np.array([0.0, 1.0, 0.0])
_MARGIN_PX = 2          # a point on the image's border is not counted as seen (as frame_path)
_MIN_DEPTH = 0.5        # nearest a point may be to a rig camera (m)
_STANDOFF_STEP = 0.05   # the standoff scan's step (m)


class OutOfRangeWarning(UserWarning):
    """A simulated camera stands farther from the subject than a real depth camera's range."""


def check_cameras(cameras):
    """``"auto"`` or a count 1..:data:`MAX_CAMERAS` (an int, or its text); an :class:`ArgumentError` naming
    ``--cameras`` otherwise."""
    if isinstance(cameras, str):
        text = cameras.strip().lower()
        if text == "auto":
            return "auto"
        try:
            cameras = int(text)
        except ValueError:
            raise ArgumentError(f"--cameras must be 'auto' or a number of cameras 1..{MAX_CAMERAS}, "
                                f"got {cameras!r}") from None
    if isinstance(cameras, bool) or not isinstance(cameras, (int, np.integer)) or not 1 <= cameras <= MAX_CAMERAS:
        raise ArgumentError(f"--cameras must be 'auto' or a number of cameras 1..{MAX_CAMERAS}, got {cameras!r}")
    return int(cameras)


def camera_distances(camera: StereoCamera, positions, within: float | None = None,
                     margin_px: float = _MARGIN_PX) -> np.ndarray:
    """(T, J) distance (m) from ``camera``'s centre to every point of ``positions`` (T, J, 3) it sees inside its
    image, ``margin_px`` from the border (and within ``within`` m when given); NaN where it does not."""
    P = np.asarray(positions, float)
    uvz = camera.project(P.reshape(-1, 3)).reshape(P.shape)
    u, v, z = uvz[..., 0], uvz[..., 1], uvz[..., 2]
    seen = (z > 0.1) & (u >= margin_px) & (u <= camera.width - 1 - margin_px) \
        & (v >= margin_px) & (v <= camera.height - 1 - margin_px)
    d = np.linalg.norm(P - camera.centre, axis=-1)
    if within is not None:
        seen &= d <= within
    return np.where(seen, d, np.nan)


def seen_fraction(cameras, positions, within: float | None = None, margin_px: float = 0.0) -> np.ndarray:
    """(T,) fraction of each frame's points (T, J, 3) that at least one of ``cameras`` sees inside its image
    (within ``within`` m of it when given): one camera's is :func:`~.framing.visible_fraction`'s."""
    P = np.asarray(positions, float)
    seen = np.zeros(P.shape[:2], bool)
    for cam in cameras:
        seen |= np.isfinite(camera_distances(cam, P, within, margin_px))
    return seen.mean(axis=1)


def _entry(camera: StereoCamera, target, P, within) -> dict:
    d = camera_distances(camera, P, within)
    whole = np.all(np.isfinite(d), axis=1)
    return {"position": camera.position.tolist(), "target": np.asarray(target, float).tolist(),
            "distance_m": float(np.linalg.norm(camera.position - np.asarray(target, float))),
            "max_distance_m": float(np.nanmax(d)) if np.isfinite(d).any() else None,
            "frames_filmed": int(whole.sum())}


def _record(mode, cams, targets, P, extent, sensor_range, within, uncovered) -> dict:
    entries = [_entry(c, t, P, within) for c, t in zip(cams, targets)]
    far = [e["max_distance_m"] for e in entries if e["max_distance_m"] is not None]
    return {"mode": mode, "n_cameras": len(cams), "cameras": entries, "path_extent_m": extent,
            "max_distance_m": max(far) if far else None, "sensor_range_m": float(sensor_range),
            "range_limited": within is not None, "uncovered_frames": [int(t) for t in uncovered]}


class _Line:
    """The path's frame: along ``a`` (its principal horizontal direction), across ``n``, up; and the
    per-frame coordinates of every point in it."""

    def __init__(self, P, names):
        from .body import subject_frame

        flat = P.reshape(-1, 3)
        horiz = flat[:, [0, 2]]
        _, _, vt = np.linalg.svd(horiz - horiz.mean(axis=0), full_matrices=False)
        a = np.array([vt[0, 0], 0.0, vt[0, 1]])
        n = np.cross(a, _UP)
        _, forward, _ = subject_frame(P[0], names)
        if n @ forward < 0:  # the first side is the one the subject first faces
            n = -n
        self.a, self.n = a, n
        self.x, self.y, self.z = P @ a, P @ n, P[..., 1]
        self.y_mid = 0.5 * (self.y.min() + self.y.max())
        self.h = 0.5 * (self.z.min() + self.z.max())

    def intervals(self, side: int, D: float, tan_h: float, tan_v: float, R: float):
        """(lo (T,), hi (T,)): the stations (along the path, m) whose camera on ``side`` (+1: the first side,
        -1 the other) at standoff ``D`` sees every point of each frame within range ``R``; lo > hi: none."""
        depth = D - side * (self.y - self.y_mid)
        dz = np.abs(self.z - self.h)
        ok = (depth >= _MIN_DEPTH) & (dz + BODY_PAD_M <= tan_v * depth)
        reach = np.sqrt(np.clip(R ** 2 - depth ** 2 - dz ** 2, 0.0, None))
        ok &= depth ** 2 + dz ** 2 <= R ** 2
        half = np.minimum(tan_h * depth - BODY_PAD_M, reach)
        ok &= half >= 0
        lo = np.max(self.x - half, axis=1)
        hi = np.min(self.x + half, axis=1)
        bad = ~np.all(ok, axis=1)
        lo[bad], hi[bad] = np.inf, -np.inf
        return lo, hi

    def pair_intervals(self, D, tan_h, tan_v, R):
        lo1, hi1 = self.intervals(+1, D, tan_h, tan_v, R)
        lo2, hi2 = self.intervals(-1, D, tan_h, tan_v, R)
        return np.maximum(lo1, lo2), np.minimum(hi1, hi2)

    def camera(self, c: float, side: int, D: float, keep: dict):
        target = c * self.a + self.y_mid * self.n + self.h * _UP
        eye = target + side * D * self.n
        return StereoCamera.from_look_at(eye, target, **keep), target


def _stab(lo, hi) -> list:
    """The fewest points that lie in every interval [lo_t, hi_t] (the non-empty ones): greedy by right ends."""
    stations = []
    for t in np.argsort(hi, kind="stable"):
        if lo[t] > hi[t]:
            continue
        if not stations or lo[t] > stations[-1]:
            stations.append(float(hi[t]))
    return stations


def _covered(lo, hi, stations) -> np.ndarray:
    s = np.asarray(stations, float)
    if s.size == 0:
        return np.zeros(len(lo), bool)
    return np.any((s[None, :] >= lo[:, None] - 1e-9) & (s[None, :] <= hi[:, None] + 1e-9), axis=1)


def _intrinsics(camera):
    intr = camera if camera is not None else StereoCamera()
    keep = {k: getattr(intr, k) for k in ("width", "height", "fx", "fy", "cx", "cy", "baseline",
                                          "sigma_disparity")}
    tan_h = (min(intr.cx, intr.width - 1 - intr.cx) - _MARGIN_PX) / intr.fx
    tan_v = (min(intr.cy, intr.height - 1 - intr.cy) - _MARGIN_PX) / intr.fy
    return keep, tan_h, tan_v


def _rig(P, names, n_cameras, sensor_range, camera):
    """The rig's cameras, their targets and the frames none films (see the module docstring)."""
    keep, tan_h, tan_v = _intrinsics(camera)
    line = _Line(P, names)
    best = None
    D = _MIN_DEPTH + float(np.ptp(line.y)) / 2
    while D <= sensor_range + 1e-9:
        lo, hi = line.pair_intervals(D, tan_h, tan_v, sensor_range)
        if n_cameras is None:
            stations = _stab(lo, hi)
        else:
            centres = line.x.mean(axis=1)
            k = math.ceil(n_cameras / 2)
            a, b = float(centres.min()), float(centres.max())
            stations = [a + (i + 0.5) / k * (b - a) for i in range(k)]
        covered = int(_covered(lo, hi, stations).sum())
        # the most frames filmed, then the fewest stations, then the nearest standoff
        score = (-covered, len(stations))
        if best is None or score < best[0]:
            best = (score, D, stations, lo, hi)
        D += _STANDOFF_STEP
    if best is None or (n_cameras is None and not best[2]):  # no standoff films any frame
        raise ArgumentError(f"no camera within {sensor_range:g} m can film this subject whole: the subject "
                            f"stands too tall for the range (--cameras 1 films it with one camera beyond the range)")
    _, D, stations, lo, hi = best
    uncovered = np.flatnonzero(~_covered(lo, hi, stations))
    cams, targets = [], []
    for i, c in enumerate(stations):
        for side in (+1, -1):
            if n_cameras is not None and len(cams) == n_cameras:
                break
            cam, target = line.camera(c, side, D, keep)
            cams.append(cam)
            targets.append(target)
    return cams, targets, uncovered


def place_cameras(positions, joint_names=None, *, cameras="auto", sensor_range: float = SENSOR_RANGE_M,
                  camera: StereoCamera | None = None) -> tuple[tuple, dict]:
    """The simulated cameras that film the subject's recorded points ``positions`` (T, J, 3) metres, and a
    JSON-ready record of where they stand.

    ``cameras``: "auto" or a count (see the module docstring); ``sensor_range`` (m) the farthest a camera may
    be from a point it films; ``camera`` gives the intrinsics (default :class:`StereoCamera`'s).

    Returns ``(cameras, placement)``: a tuple of :class:`StereoCamera`, and a dict with ``mode`` ("front" or
    "side": one camera as :func:`frame_path` places it, whose own keys ``position``, ``target``,
    ``distance_m`` it keeps; "rig": several), ``n_cameras``, ``cameras`` (each camera's ``position`` and
    ``target`` m, ``distance_m`` from its target, ``max_distance_m`` to the farthest recorded point it
    sees, ``frames_filmed``: frames it sees whole), ``path_extent_m``, ``max_distance_m`` (the farthest any
    camera is from a point it films), ``sensor_range_m``, ``range_limited`` (a rig camera's cloud keeps only
    the points within range) and ``uncovered_frames`` (frames no camera films whole within range).
    """
    P = np.asarray(positions, float)
    if P.ndim != 3 or P.shape[-1] != 3 or len(P) == 0 or not np.all(np.isfinite(P)):
        raise ArgumentError(f"positions must be finite with shape (T, J, 3), got {np.shape(positions)}")
    if not (isinstance(sensor_range, (int, float)) and math.isfinite(sensor_range) and sensor_range > 0):
        raise ArgumentError(f"sensor_range must be a positive number of metres, got {sensor_range!r}")
    n = check_cameras(cameras)
    single, where = frame_path(P, joint_names, camera=camera)
    far = float(np.max(np.linalg.norm(P - single.centre, axis=-1)))
    whole = visible_fraction(single, P, margin_px=_MARGIN_PX).min() >= 1.0
    if n == 1 or (n == "auto" and whole and far <= sensor_range):
        if far > sensor_range:
            warnings.warn(f"one camera stands {far:.1f} m from the farthest point it films, beyond a depth "
                          f"camera's range of {sensor_range:g} m (--cameras auto places several)",
                          OutOfRangeWarning, stacklevel=2)
        uncovered = np.flatnonzero(visible_fraction(single, P, margin_px=_MARGIN_PX) < 1.0)
        rec = _record(where["mode"], [single], [where["target"]], P, where["path_extent_m"], sensor_range,
                      None, uncovered)
        return (single,), {**where, **rec}
    cams, targets, uncovered = _rig(P, joint_names, None if n == "auto" else n, sensor_range, camera)
    if len(uncovered):
        warnings.warn(f"{len(uncovered)} of {len(P)} frames are filmed whole by no camera within "
                      f"{sensor_range:g} m (first: frame {int(uncovered[0])})", OutOfRangeWarning, stacklevel=2)
    rec = _record("rig", cams, targets, P, where["path_extent_m"], sensor_range, sensor_range, uncovered)
    return tuple(cams), rec


def film(skeleton, positions, cameras, seed, n_points: int, *, within: float | None = None, fuse: bool = True,
         **kw) -> list:
    """The fused point clouds of ``cameras`` filming the body at ``positions`` (T, J, 3): a list of T (K_t, 3).

    Every camera films with its own stream of ``seed`` (a ``SeedSequence``; ``SeedSequence.spawn``), keeps
    its points within ``within`` m (None: all), and the frame's clouds are concatenated camera by camera,
    then (``fuse``) subsampled to ``n_points`` with a stream of their own. Keywords go to
    :func:`artrack.simulation.sensor.simulate_sequence`. One camera is :func:`simulate_sequence` itself,
    seeded ``seed`` (the clouds of a single camera do not depend on this function).
    """
    cams = list(cameras)
    if len(cams) == 1 and within is None:
        return simulate_sequence(skeleton, None, cams[0], seed, n_points, positions=positions, **kw)
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    streams = seq.spawn(len(cams) + 1)
    per = []
    for cam, s in zip(cams, streams):
        clouds = simulate_sequence(skeleton, None, cam, s, n_points, positions=positions, **kw)
        if within is not None:
            clouds = [c[np.linalg.norm(c - cam.centre, axis=1) <= within] for c in clouds]
        per.append(clouds)
    T = len(per[0])
    merged = [np.concatenate([p[t] for p in per]) for t in range(T)]
    if not fuse:
        return merged
    gens = [np.random.default_rng(s) for s in streams[-1].spawn(T)]
    return [np.ascontiguousarray(subsample(merged[t], n_points, gens[t])) for t in range(T)]


def describe_cameras(placement: dict) -> list[str]:
    """One line a camera of a placement record: ``camera 2 of 3 at (x, y, z) m, 3.9 m from the subject``."""
    cams = placement.get("cameras") or []
    lines = []
    for i, c in enumerate(cams):
        x, y, z = c["position"]
        far = c.get("max_distance_m")
        where = f"{far:.1f} m from the subject" if far is not None else "seeing none of the subject"
        lines.append(f"camera {i + 1} of {len(cams)} at ({x:.2f}, {y:.2f}, {z:.2f}) m, {where}")
    return lines
