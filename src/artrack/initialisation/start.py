"""A start from the point clouds alone: body size, place and pose of a person nobody recorded.

:func:`initialise` takes the first frames of a sequence and returns the
tracking model scaled to the person, its pose at frame 0, the floor and the
up axis. Steps (the first three are :mod:`artrack.initialisation.person`):

1. every frame is checked (empty, too few points, NaN: a
   :class:`~artrack.errors.PointCloudError` naming the source and frame) and
   voxel-downsampled to ``search_points`` (default 300) for the search;
2. the up axis and floor (RANSAC), the canonical frame (+Y up), the
   person's cluster in every first frame (clutter ignored);
3. the height ``H`` (floor to the top of the points) gives the first model:
   the built-in human (:func:`artrack.core.humans.default_human`, 1.75 m) with
   every offset and skin radius scaled by ``H / 1.75`` (its anthropometric
   ratios; :func:`scaled_human`);
4. **the heading's curve**: standing poses at :data:`HEADING_STEPS` headings, each with every pair of
   a few arm configurations, all scored in one batched call of the search score
   (:func:`artrack.initialisation.quick.heading_scores`). The score ``s`` is the skin likelihood at
   sensor level (σ = 3 cm, τ = 10 cm) plus a coverage term (the limbs must lie on points), with one
   camera a free-space term, an overlap term (two parts' solids must not share space:
   :mod:`artrack.search.overlap`) and a weak natural-pose term (see
   :class:`artrack.search.annealing.SearchScore`);
5. **the heading hypotheses**: a cylinder body looks alike from the front and the back and says little
   about a turn of ±20° (a round torso), so the heading is measured from the cloud — the horizontal
   principal axis of the points at hip height is the hips' line
   (:func:`artrack.search.annealing.torso_heading`, its sense nearest the curve's best) — and both of its
   senses are fitted with the heading held, each by ``restarts`` (default 2) independent refinements from
   the curve's best pose at that heading, the best kept (:func:`artrack.initialisation.quick.refine_sense`:
   a local anneal of ``n_particles`` particles and ``layers`` layers, the **per-limb restarts** of
   :func:`artrack.search.limbs.limb_restarts` — every arm and leg refitted from its canonical
   configurations in batched calls — and another local anneal). When the hips show no clear axis, the
   curve's best heading and its other three quarter-turns are the hypotheses. The two best are followed
   through the first ``frames`` frames (a local anneal a frame). Where the anatomy contradicts the
   follow-up (the losing sense holds its hands in front, :mod:`artrack.initialisation.facing`), both senses
   go on to their own bone fits (step 6) instead of the loser being searched again;
6. **the body size**: factors ``1 ± SIZE_SPAN`` of the measured height (``SIZE_STEPS`` values) are each
   scored by a local anneal on three of the first frames, the best refined by a parabola through its
   neighbours; then **every bone length** (torso, head, shoulder width and height, upper arm, forearm,
   hip width and drop, thigh, shank; left/right symmetric) is fitted jointly with the poses of three of
   the first frames by robust least squares on the points' distances to the skin, the stature held
   (:func:`artrack.initialisation.body_fit.fit_body`). **Front or back**: where the follow-up scores of the
   two senses are within :data:`REFIT_MARGIN` front/back ties or :data:`NOISE_MARGIN` times the spread
   between one sense's restarts (the search's own noise: a missed limb loses by that much), or the anatomy
   contradicts them, each sense gets its own bone fit (a sense must not lose only because the built-in
   proportions fit it worse, or because its pose search missed a limb the bone fit's free poses find) and
   the better fitted body wins; otherwise the follow-up decides and one body is fitted. Where the
   evidence cannot decide — the scores within the tie (:data:`~artrack.initialisation.facing.TIE_PER_POINT`
   a point, :data:`~artrack.initialisation.facing.FULL_SKIN_TIE` times that for fused clouds, or the spread
   between one sense's restarts, whichever is larger) or the score and the anatomy
   disagreeing — the anatomy's pick is the start's pose and the other sense is kept
   too (``theta0_other``; the tracker starts half its particles there:
   :func:`artrack.initialisation.facing.keep_both_senses`), and ``diagnostics["sense"]`` says
   ``"both kept"`` with the two scores. The frame-0 pose is then fitted once more on the final model (a
   local anneal, a heading sweep of ±20° and the hips' heading).

Cost: the search works on ``search_points`` (300) points a frame, in few and large batched calls (a call's
fixed cost — the likelihood's preparation, the compiled kernels' parallel start-up — is what many small
calls pay; the start runs the kernels on :data:`START_THREADS` thread); the score's coverage and free-space
terms are one compiled pass over the points (:mod:`artrack.search._coverage_numba`). With no floor the up
axis' sense is a quick fit both ways up on the first frame (:mod:`artrack.initialisation.upright`). The
measured times, in steps of the paper's filter, are in docs/benchmarks.md (``artrack bench --section
init``). The start is a deterministic function of the clouds and the ``rng``.

Shapes and units: clouds (K, 3) metres in the input frame; ``theta0`` (D,)
in the canonical frame (``points @ rotation.T``, +Y up, the floor, if seen,
at ``floor_height``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.humans import BUILTIN_STATURE, default_human
from ..core.kinematics import forward_kinematics
from ..core.skeleton import Skeleton
from ..errors import ArgumentError
from .body_fit import PARAMETERS, builtin_parameters, fit_body
from ..search.annealing import SearchScore, follow, heading_sweep, local, retarget, set_heading, torso_heading
from ..observation.likelihood import HalfCylinderLikelihood
from .facing import TIE_PER_POINT, choose_sense, hands_forward, sense_kept, tie_for
from .quick import heading_scores, parabola_peak, refine_sense
from .person import (UP_AXES, PersonNotFoundError, check_frame, estimate_height, find_floor, find_person, principal_up, up_rotation,
                     voxel_downsample)
from .people import people_in_start

__all__ = ["Initialisation", "initialise", "scaled_human", "stature", "DEFAULT_STATURE"]

#: height of the built-in human, metres
DEFAULT_STATURE = BUILTIN_STATURE
_REST_HEAD_ANKLE = None  # the built-in human's rest (head − ankle) height, filled lazily
#: headings of the heading's curve (initialisation/quick.py), evenly over the full turn
HEADING_STEPS = 12
#: the body-size search: factors 1 ± SIZE_SPAN of the measured height, SIZE_STEPS of them
SIZE_SPAN, SIZE_STEPS = 0.1, 5
#: threads of the compiled kernels during the start (see :func:`_start_threads`)
START_THREADS = 1
#: the second sense gets its own bone fit unless its follow-up scored worse by more than this many times the
#: front/back tie (:data:`~artrack.initialisation.facing.TIE_PER_POINT`): a fit of other proportions moves a
#: sense's score by far less than that
REFIT_MARGIN = 5.0
#: metres by which the losing sense's hands must lie further forward than the winner's for the anatomy to
#: contradict the score (:func:`~artrack.initialisation.facing.hands_forward`)
HANDS_MARGIN = 0.02
#: the follow-up's gap between the senses counts as the search's own noise while it is within this many
#: times the spread between one sense's restarts (a range of two draws underestimates the spread of the
#: search's scores): then both senses get their own bone fit, and the fitted bodies decide
NOISE_MARGIN = 2.0


def _rest(model: Skeleton) -> np.ndarray:
    return forward_kinematics(model, model.zero_pose()[None, :])[0]


def stature(model: Skeleton) -> float:
    """The height (m) of a tracking model: its rest head-above-ankle height × the built-in human's ratio.

    The built-in human is 1.75 m tall; its rest head joint lies 1.57 m above its
    ankles, so a model's stature is (head − ankle) × 1.75 / 1.57.
    """
    global _REST_HEAD_ANKLE
    if _REST_HEAD_ANKLE is None:
        d = default_human()
        p = _rest(d)
        _REST_HEAD_ANKLE = float(p[d.index("head"), 1] - 0.5 * (p[d.index("l_ankle"), 1] + p[d.index("r_ankle"), 1]))
    p = _rest(model)
    h = float(p[model.index("head"), 1] - 0.5 * (p[model.index("l_ankle"), 1] + p[model.index("r_ankle"), 1]))
    return h * DEFAULT_STATURE / _REST_HEAD_ANKLE


_GROUPS = {"arms": ("l_elbow", "l_wrist", "r_elbow", "r_wrist"),
           "legs": ("l_knee", "l_ankle", "r_knee", "r_ankle")}


def scaled_human(height: float, arms: float = 1.0, legs: float = 1.0) -> Skeleton:
    """The built-in human scaled to ``height`` metres, its arm and leg segments by the extra factors."""
    if not (np.isfinite(height) and 0.5 <= height <= 2.6):
        raise ArgumentError(f"height must be between 0.5 and 2.6 m, got {height}")
    base = default_human()
    s = height / DEFAULT_STATURE
    off = base.offsets * s
    for group, f in (("arms", arms), ("legs", legs)):
        for name in _GROUPS[group]:
            off[base.index(name)] *= f
    model = base.replace(offsets=off, name=f"stranger({height:.2f} m)")
    # skin radii: the built-in proportions, scaled with the body
    return model.with_radii(base.radii * s)


@dataclass(frozen=True, eq=False)
class Initialisation:
    """What :func:`initialise` found.

    Attributes
    ----------
    model : Skeleton — the tracking model scaled to the person
    theta0 : (D,) — the pose of frame 0, canonical frame
    rotation : (3, 3) — canonical-from-input rotation (points_canonical = points @ rotation.T)
    up_axis : str — "y", "z", "-y" or "-z": the input's up axis
    up_source : str — "floor" (a RANSAC floor plane), "principal-axis" or "given"
    floor_height : float or None — the floor's height in the canonical frame, metres
    height : float — the person's height (stature of ``model``), metres
    heading : float — the root's heading about +Y, radians in [0, 2π) (0 faces +Z)
    root : (3,) — the root (pelvis) position in the input frame, metres
    skin : str — the skin the search used ("half" or "full")
    diagnostics : dict — JSON-ready details (measured height, scores, clusters, seconds); ``"sense"``: the
        front/back choice, ``"decided"`` or ``"both kept"`` (the two senses' fits within
        :data:`~artrack.initialisation.facing.TIE_PER_POINT` a point), the two scores and the tie's width
    theta0_other : (D,) or None — where the front/back could not be decided, the other sense's frame-0 pose
        (the tracker starts half its particles there); None when decided
    """

    model: Skeleton
    theta0: np.ndarray
    rotation: np.ndarray
    up_axis: str
    up_source: str
    floor_height: float | None
    height: float
    heading: float
    root: np.ndarray
    skin: str
    diagnostics: dict = field(default_factory=dict)
    theta0_other: np.ndarray | None = None

    def to_canonical(self, points) -> np.ndarray:
        """Points (K, 3) of the input frame in the canonical frame."""
        return np.asarray(points, float) @ self.rotation.T

    def canonical_points(self, points, floor_margin: float = 0.03) -> np.ndarray:
        """What the tracker sees of a frame: the finite points in the canonical frame, those within
        ``floor_margin`` (m) of the floor (where one was found) dropped."""
        P = np.asarray(points, float).reshape(-1, 3)
        P = P[np.all(np.isfinite(P), axis=1)] @ self.rotation.T
        if self.floor_height is not None:
            P = P[P[:, 1] > self.floor_height + floor_margin]
        return P


def _up_from_person(cloud, where) -> str:
    """"y" or "z" with no floor seen: the axis along which a person stands in the cloud.

    Each of the two conventions is tried: the one in which a person-sized
    cluster is found wins; when both find one, the one whose person is taller
    against its width (a standing person); when neither, the axis nearest to
    the cloud's largest principal axis (:func:`artrack.initialisation.person.principal_up`),
    whose search then reports what it found.
    """
    best, best_ratio = None, -np.inf
    for name in ("y", "z"):
        P = cloud @ up_rotation(UP_AXES[name]).T
        try:
            C, _ = find_person(P, None, where)
        except PersonNotFoundError:
            continue
        ratio = float(np.ptp(C[:, 1]) / max(np.max(np.ptp(C[:, [0, 2]], axis=0)), 1e-6))
        if ratio > best_ratio:
            best, best_ratio = name, ratio
    return best if best is not None else principal_up(cloud)


def compare_fits(body, clouds, lik_for, rng, n_loc):
    """A fitted body's summed search score over ``clouds`` (its poses polished by a local anneal each)."""
    lik = lik_for(body.model)
    return float(sum(local(body.model, lik, P, t, rng, n=n_loc, layers=3)[1] for P, t in zip(clouds, body.poses)))


def _start_threads(fn):
    """``fn`` run with the compiled kernels on at most :data:`START_THREADS` threads, restored afterwards.

    The start scores many small batches (tens to a few hundred poses on a few hundred points): a parallel
    region's start-up costs more than its threads save there, and far more on a machine whose cores are
    busy with other work (every region waits for its slowest thread to be scheduled). The tracker's large
    batches keep their threads.
    """
    import functools

    @functools.wraps(fn)
    def run(*args, **kwargs):
        import numba

        before = numba.get_num_threads()
        numba.set_num_threads(max(1, min(before, START_THREADS)))
        try:
            return fn(*args, **kwargs)
        finally:
            numba.set_num_threads(before)

    return run


# --------------------------------------------------------------------------- entry point
@_start_threads
def initialise(points_frames, *, rng: np.random.Generator, skin: str = "full", camera_centre=None,
               up: str | None = None, frames: int = 5, n_particles: int = 60, layers: int = 4,
               search_points: int = 300, refine: bool = True, source: str | None = None,
               fit_points: int = 150, fit_iterations: int = 6, restarts: int = 2,
               person="largest") -> Initialisation:
    """Body size, place and pose of the person in the first frames of a sequence.

    Parameters
    ----------
    points_frames : sequence of (K_t, 3) clouds, metres (the first ``frames`` are used)
    rng : numpy.random.Generator
    skin : "half" (one camera at ``camera_centre``) or "full" (fused clouds: every side seen)
    camera_centre : (3,) metres in the input frame (needed by the half skin), or None
    up : None (find it), or "y", "z", "-y", "-z"
    frames : how many first frames to use (≥ 1)
    n_particles, layers : the refining anneals' particles and layers (see the module docstring)
    search_points : points a frame the search works on (voxel-downsampled)
    refine : refine the body size over the frames (else the measured height alone)
    fit_points, fit_iterations : points a frame and solver iterations of the bone-length fit
        (:func:`artrack.initialisation.body_fit.fit_body`)
    restarts : independent refinements per heading hypothesis (the best kept; their spread is the search's
        noise, below which the two senses count as tied)
    source : the file the clouds came from, for error messages
    person : which person of several: "largest", "nearest" or an index from the left
        (:mod:`artrack.initialisation.people`; ``diagnostics["people"]`` says whom the clouds hold)
    """
    import time

    if not isinstance(rng, np.random.Generator):
        raise TypeError("rng must be a numpy.random.Generator")
    if skin not in ("half", "full"):
        raise ArgumentError(f"skin must be 'half' or 'full', got {skin!r}")
    if skin == "half" and camera_centre is None:
        raise ArgumentError("the half-cylinder skin needs the camera centre")
    if up is not None and up not in UP_AXES:
        raise ArgumentError(f"up must be one of {', '.join(UP_AXES)}, got {up!r}")
    if int(frames) < 1:
        raise ArgumentError(f"frames must be at least 1, got {frames}")
    where = source or "the point clouds"
    up_diag = None
    t0 = time.perf_counter()
    clouds = list(points_frames)[: int(frames)]
    if not clouds:
        raise ArgumentError(f"{where}: no frames to start from")
    raw = [check_frame(c, f"{where} (frame {t})") for t, c in enumerate(clouds)]
    # up axis and floor, from the first frame
    floor = find_floor(raw[0], rng)
    if up is not None:
        up_vec = np.asarray(UP_AXES[up], float)
        up_source, up_name = "given", up
        if floor is not None and float(floor.normal @ up_vec) < np.cos(np.deg2rad(25)):
            floor = None  # the plane found is not a floor of the given up axis
    elif floor is not None:
        up_vec, up_source, up_name = floor.normal, "floor", floor.axis
    else:
        # the axis from the person's shape, its sense from the body's fit both ways up (a camera's own frame
        # has up along -Y; initialisation/upright.py); on a copy of the generator, so that the rest of the
        # start draws what it drew before the sense was asked
        import copy

        from .upright import up_sense

        up_name, up_diag = up_sense(raw, _up_from_person(raw[0], where), copy.deepcopy(rng), model_for=scaled_human,
                                    skin=skin, camera_centre=camera_centre, n_particles=n_particles, layers=layers,
                                    search_points=search_points, frames=1)
        up_vec, up_source = np.asarray(UP_AXES[up_name], float), "principal-axis"
    R = up_rotation(floor.normal if floor is not None else up_vec)
    floor_y = None if floor is None else float(floor.offset)  # n·x = d -> canonical y = d
    canon = [P @ R.T for P in raw]
    cam_c = None if camera_centre is None else R @ np.asarray(camera_centre, float).reshape(3)
    chosen, info = people_in_start(canon, floor_y, where, person=person, camera_centre=cam_c, rotation=R)
    persons = [voxel_downsample(C, search_points) for C in chosen]
    measured = estimate_height(persons, floor_y)
    height0 = float(np.clip(measured, 0.9, 2.2))
    cam = None if camera_centre is None else R @ np.asarray(camera_centre, float).reshape(3)

    def lik_for(model):
        return SearchScore(model, HalfCylinderLikelihood(model, cam, sigma=0.03, tau=0.10, skin=skin))

    model = scaled_human(height0)
    lik = lik_for(model)
    P0 = persons[0]
    centre = np.median(P0[:, [0, 2]], axis=0)
    ground = floor_y if floor_y is not None else float(np.percentile(P0[:, 1], 0.3))
    base = _rest(model)
    leg = float(base[0, 1] - base[model.index("l_ankle"), 1])
    root_y = ground + leg + 0.02 * height0 / DEFAULT_STATURE
    iy = model.dof_index("pelvis.Ry")
    n_loc = max(20, int(n_particles))
    n_small = max(16, n_loc // 2)
    tick = {"start": time.perf_counter() - t0}
    # the heading's curve: standing poses at a grid of headings, each with every pair of grid arm
    # configurations, scored in one call (initialisation/quick.py); then the hips' line, its two senses
    grid = np.arange(HEADING_STEPS) * (2 * np.pi / HEADING_STEPS)
    curve, grid_best = heading_scores(model, lik, P0, centre, root_y, grid)
    ya = float(grid[int(np.argmax(curve))])
    psi = torso_heading(P0, ground, height0, ya)
    hyps = [psi, psi + np.pi] if psi is not None else [ya + q * np.pi / 2 for q in range(4)]

    def start_pose(h):
        """The grid's best pose at the heading nearest ``h``, turned to ``h``."""
        k = int(np.argmin(np.abs(np.angle(np.exp(1j * (grid - h))))))
        t = grid_best[k].copy()
        t[iy] = h
        return t

    spreads = []  # the score's spread between independent refinements of one sense: the search's own noise

    def search_sense(h, tries):
        """The best of ``tries`` refinements with the heading held at ``h``: (frame-0 score, pose)."""
        out = [refine_sense(model, lik, P0, start_pose(h), rng, n=n_loc, layers=layers)[::-1]
               for _ in range(max(1, int(tries)))]
        spreads.append(float(np.ptp([c[0] for c in out])))
        return max(out, key=lambda c: c[0])

    scored = [search_sense(h, restarts) for h in hyps]
    scored.sort(key=lambda c: -c[0])
    tick["global"] = time.perf_counter() - t0
    followed = [follow(model, lik, persons, t, rng, n=n_small, layers=3) for _, t in scored[:2]]
    best = int(np.argmax([f[1] for f in followed]))

    def contradicted(best):
        """Whether the anatomy contradicts the follow-up: the losing sense holds its hands further forward.
        Then both senses get their own bone fit below and, where the fitted scores still disagree with the
        hands, both are kept for the tracker to decide (rather than a second, wider pose search of the loser:
        the start's largest cost where the hands disagree, for a verdict the bone fits revise anyway)."""
        fwd = [hands_forward(model, np.array(f[0])) for f in followed]
        return len(followed) == 2 and fwd[1 - best] > fwd[best] + HANDS_MARGIN

    n_follow = sum(len(c) for c in persons)
    gap = abs(followed[0][1] - followed[1][1]) if len(followed) == 2 else np.inf
    # within noise: under the front/back tie, or under the restarts' spread (per point of frame 0, over the frames)
    noise = max(spreads) / len(P0) * n_follow if spreads else 0.0
    tie = max(TIE_PER_POINT * n_follow, noise)
    poses = followed[best][0]
    tick["hypotheses"] = time.perf_counter() - t0
    # how far the person travelled over the first frames (m a frame, horizontal, net): walking or standing.
    # From the person's points (their trimmed mean, priors.state.start.cloud_step), not the followed poses:
    # a short search's root wanders by a centimetre a frame, a walking threshold's worth
    from ..priors.state.start import cloud_step

    step = cloud_step(chosen[0], chosen[-1]) if len(chosen) > 1 else None
    if step is not None:
        root_step = float(np.linalg.norm(step[0][[0, 2]]) / (len(chosen) - 1))
    else:
        ixz = [model.dof_index("pelvis.Tx"), model.dof_index("pelvis.Tz")]
        root_step = (float(np.linalg.norm(poses[-1][ixz] - poses[0][ixz]) / (len(poses) - 1))
                     if len(poses) > 1 else None)
    hyp = [{"heading_deg": float(np.rad2deg(t[iy])) % 360, "frame0": float(ll),
            "frames": float(followed[i][1]) if i < 2 else None} for i, (ll, t) in enumerate(scored)]
    sizes = {"heading_curve": [round(float(v), 1) for v in curve]}
    height, arms, legs = height0, 1.0, 1.0
    check = sorted({0, len(persons) // 2, len(persons) - 1})
    # front or back on the follow-up alone (the same model for both senses); the bone fits below revise it
    tied = bool(gap <= tie)
    sense = {"sense": "both kept" if tied else "decided", "by": "tie" if tied else "score", "on": "follow-up",
             "scores": [round(float(f[1]), 1) for f in followed], "tie_below": round(tie, 1)}
    other = followed[1 - best][0][0] if tied else None
    follow_sense = sense
    if refine:
        def score(h):
            m = scaled_human(h)
            lk = lik_for(m)
            return sum(local(m, lk, persons[t], retarget(poses[t], model, m, floor_y), rng, n=n_small,
                             layers=4)[1] for t in check)

        factors = np.linspace(1.0 - SIZE_SPAN, 1.0 + SIZE_SPAN, SIZE_STEPS)
        hgrid = [float(np.clip(height0 * f, 0.95, 2.15)) for f in factors]
        s = [score(h) for h in hgrid]
        height = float(np.clip(height0 * parabola_peak(factors, s), 0.95, 2.15))
        sizes["height"] = dict(zip([round(h, 3) for h in hgrid], [round(v, 1) for v in s]))
    tick["size"] = time.perf_counter() - t0
    final = scaled_human(height)
    start = retarget(poses[0], model, final, floor_y)
    if refine:
        # every bone length (left/right symmetric) and the poses of three frames, fitted jointly to the clouds,
        # for each of the two best heading hypotheses (the front/back ambiguity): each gets its own body, and
        # the better fit over the frames wins; a tie keeps both senses for the tracker
        frames_fit = [persons[t] for t in check]
        small_fit = [voxel_downsample(c, fit_points) for c in frames_fit]
        order = [best] + [i for i in range(len(followed)) if i != best]

        def fit_hypothesis(frame_poses, i):
            start_poses = np.array([retarget(frame_poses[t], model, final, floor_y) for t in check])
            body = fit_body(final, small_fit, start_poses, height, max_nfev=fit_iterations)
            return compare_fits(body, frames_fit, lik_for, rng, n_small), i, body

        other = None
        # the search's own noise: a sense whose pose search missed a limb loses by about that much
        doubtful = len(followed) == 2 and gap <= NOISE_MARGIN * noise
        both = gap <= REFIT_MARGIN * TIE_PER_POINT * n_follow or contradicted(best) or doubtful
        fits = [fit_hypothesis(followed[i][0], i) for i in order[: 2 if both else 1]]
        fwd = [hands_forward(b.model, b.poses) for _, _, b in fits]
        n_pts = sum(len(c) for c in frames_fit)
        k, why = choose_sense([f[0] for f in fits], fwd, n_pts, tie_for(skin))
        # the score and the anatomy disagree (the losing sense has its hands in front, the winner behind): the
        # evidence does not decide, the anatomy's pick goes first and both senses are kept
        conflict = len(fits) == 2 and why == "score" and fwd[1 - k] > fwd[k] + HANDS_MARGIN
        if conflict:
            k = 1 - k
        sizes["hypotheses"] = [{"hypothesis": i, "heading_deg": round(float(np.rad2deg(b.poses[0][iy])) % 360, 1),
                                "score": round(sc, 1), "hands_forward_m": round(w, 3)}
                               for (sc, i, b), w in zip(fits, fwd)]
        sizes["sense"] = {"kept": fits[k][1], "by": "hands" if conflict else why}
        # undecided: the fitted bodies' scores tie, or they and the anatomy disagree
        sense = {"sense": "both kept" if conflict else sense_kept(why), "by": "conflict" if conflict else why,
                 "scores": [round(f[0], 1) for f in fits], "tie_below": round(tie_for(skin) * n_pts, 1)}
        _, pick, body = fits[k]
        if pick != best:
            best, poses = pick, followed[pick][0]
        final, start = body.model, body.poses[0]
        if not both:  # decided on the follow-up by more than REFIT_MARGIN ties: one bone fit
            sense = {**follow_sense, "sense": "decided", "by": "score"}
        if sense["sense"] == "both kept":
            other = retarget(fits[1 - k][2].poses[0], fits[1 - k][2].model, final, floor_y)
        sizes["bones"] = {"factors": {k: round(v, 3) for k, v in body.factors.items()},
                          "cost": [round(body.cost_before, 1), round(body.cost_after, 1)],
                          "evaluations": body.evaluations, "seconds": round(body.seconds, 2)}
        b = dict(zip(PARAMETERS, builtin_parameters(height)))
        f = body.factors

        def length_factor(upper, lower):  # of the whole limb, for the diagnostics' arm and leg factors
            return float((f[upper] * b[upper] + f[lower] * b[lower]) / (b[upper] + b[lower]))

        arms, legs = length_factor("upper_arm", "forearm"), length_factor("thigh", "shank")
    tick["bones"] = time.perf_counter() - t0
    lik_final = lik_for(final)
    theta0, ll0 = local(final, lik_final, P0, start, rng, n=n_loc, layers=layers)
    theta0, ll0 = heading_sweep(final, lik_final, P0, theta0, rng, span=np.deg2rad(20), steps=5, n=n_small)
    psi = torso_heading(P0, ground, stature(final), float(theta0[iy]))
    if psi is not None and abs(psi - theta0[iy]) <= np.deg2rad(45):
        theta0, ll0 = set_heading(final, lik_final, P0, theta0, psi, rng, n_small)
    theta0 = final.clip(theta0)
    if other is not None:
        other = final.clip(local(final, lik_final, P0, final.clip(other), rng, n=n_small, layers=layers)[0])
    tick["final"] = time.perf_counter() - t0
    heading = float(np.mod(theta0[final.dof_index("pelvis.Ry")], 2 * np.pi))
    root_c = forward_kinematics(final, theta0[None, :])[0, 0]
    diag = {"measured_height_m": measured, "arm_factor": arms, "leg_factor": legs,
            "bone_factors": sizes.get("bones", {}).get("factors"), "root_step_m": root_step,
            "heading_hypotheses": hyp, "size_scores": sizes, "log_likelihood_frame0": ll0,
            "frames_used": len(persons), "search_points": int(len(P0)),
            "floor_inliers": None if floor is None else floor.inliers,
            "clusters_frame0": info["clusters"] if info else [], "stage_seconds": tick, "up_sense": up_diag,
            "people": info["people"], "sense": sense,
            "seconds": time.perf_counter() - t0}
    return Initialisation(model=final, theta0=theta0, rotation=R, up_axis=up_name, up_source=up_source,
                          floor_height=floor_y, height=stature(final), heading=heading, root=R.T @ root_c,
                          skin=skin, diagnostics=diag, theta0_other=other)
