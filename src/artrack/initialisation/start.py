"""A start from the point clouds alone: body size, place and pose of a person nobody recorded.

:func:`initialise` takes the first frames of a sequence and returns the
tracking model scaled to the person, its pose at frame 0, the floor and the
up axis. Steps (the first three are :mod:`artrack.initialisation.person`):

1. every frame is checked (empty, too few points, NaN: a
   :class:`~artrack.errors.PointCloudError` naming the source and frame) and
   voxel-downsampled to ``search_points`` (default 600) for the search;
2. the up axis and floor (RANSAC), the canonical frame (+Y up), the
   person's cluster in every first frame (clutter ignored);
3. the height ``H`` (floor to the top of the points) gives the first model:
   the built-in human (:func:`artrack.core.humans.default_human`, 1.75 m) with
   every offset and skin radius scaled by ``H / 1.75`` (its anthropometric
   ratios; :func:`scaled_human`);
4. **the pose: an annealed particle filter** (Deutscher, Blake & Reid, CVPR
   2000) over all 28 DoFs. ``n_particles`` (default 500) poses are drawn with
   the heading uniform over 360°, the root on the cluster's centre (x, z) at
   the leg length above the floor (± 8 cm, ± 4 cm), the arms uniform over the
   joint limits, the legs over a walking/kicking sub-box and torso and neck
   near upright. Each of ``layers`` (default 10) layers weighs the particles
   by ``exp(β_m s(θ))`` with ``β_m`` chosen by bisection so that the
   effective sample size is half the particles (Deutscher's survival rate
   α = 0.5), resamples them (systematic) and diffuses them with Gaussian
   noise of 0.6 × the particles' own spread per DoF (shrinking as they agree,
   floored at 5 mm and 0.01 rad). The best pose seen is kept. The score
   ``s`` is the skin likelihood at sensor level (σ = 3 cm, τ = 10 cm) plus a
   coverage term (the limbs must lie on points), an overlap term (two parts'
   solids must not share space: :mod:`artrack.search.overlap`) and a weak
   natural-pose term (see :class:`artrack.search.annealing.SearchScore`);
5. **the heading**: a cylinder body looks alike from the front and the back
   and says little about a turn of ±20° (a round torso), so the heading is
   measured from the cloud — the horizontal principal axis of the points at
   hip height is the hips' line (:func:`artrack.search.annealing.torso_heading`) — and both of its
   senses are fitted with the heading held, each by ``restarts`` (default 2)
   independent searches, the best kept: an anneal (``n_particles / 2``), a
   limb-by-limb search (each limb's DoFs drawn over their box, the rest held:
   partitioned sampling), a local anneal, the **per-limb restarts** of
   :func:`artrack.search.limbs.limb_restarts` (every arm and leg refitted
   from 24 / 12 canonical configurations — hanging, forward, raised, sideways,
   bent — the best kept per limb), another limb-by-limb search and a local
   anneal. Both senses are followed through the first ``frames`` frames (a
   local anneal a frame). When the hips show no clear axis, four quarter-turn
   hypotheses around the global anneal's answer are compared instead;
6. **the body size, refined**: global scale factors ``0.88 … 1.12`` of the
   height (7 values) are each scored by the same local anneal over three of
   the first frames and the best kept (bounded: a child of 1.0 m and an adult
   of 2.0 m are both reachable from the measured height); then **every bone
   length** (torso, head, shoulder width and height, upper arm, forearm, hip
   width and drop, thigh, shank; left/right symmetric) is fitted jointly with
   the poses of those three frames by robust least squares on the points'
   distances to the skin, the stature held at the height search's
   (:func:`artrack.initialisation.body_fit.fit_body`, bounds from anthropometric
   ranges). **Front or back**: the bone fit is made for the two best heading
   hypotheses (both senses of the hips' line), each from its own poses, and
   the one whose fitted body scores better over those frames is kept — a tie
   (under 0.01 log units a point and frame) is settled by the side the hands
   are on (:mod:`artrack.initialisation.facing`); a sense must not lose only because
   the built-in proportions fit it worse. The frame-0 pose is then fitted once
   more on the final model (local anneal, limb search, the per-limb restarts,
   a heading sweep of ±30° and the hips' heading).

Cost, in score evaluations of one pose on ``search_points`` (600) points:
the global anneal ``n_particles · layers`` (5,000) and the held-heading
fits ``2 senses · restarts · (n/2 · layers + 2 · 5 limbs · 0.3 n · 6 + 2 · 0.6 n · 6 + 7,000)``
(≈ 60,000; the per-limb restarts' 7,000 in large batches, cheap per evaluation),
the follow-up ``2 · frames · 0.4 n · 4`` (8,000), the height search
``7 · 3 · 0.4 n · 4`` (≈ 17,000), the bone fit's start (3 local anneals, ≈ 2,000)
and the final fit (≈ 15,000): about 110,000 evaluations; plus two bone-length fits
(``fit_iterations`` = 20 trust-region steps of ~40 evaluations of the
least-squares residuals on ``fit_points`` = 400 points a frame). The measured
times are in docs/benchmarks.md (``artrack bench --section init``). The start is
a deterministic function of the clouds and the ``rng``.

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
from ..search.annealing import (SearchScore, anneal, draw_global, follow, heading_sweep, limb_search, local, retarget,
                        set_heading, torso_heading)
from ..observation.likelihood import HalfCylinderLikelihood
from .facing import choose_sense, hands_forward
from ..search.limbs import limb_restarts
from .person import (UP_AXES, PersonNotFoundError, check_frame, estimate_height, find_floor, find_person, principal_up, up_rotation,
                     voxel_downsample)

__all__ = ["Initialisation", "initialise", "scaled_human", "stature", "DEFAULT_STATURE"]

#: height of the built-in human, metres
DEFAULT_STATURE = BUILTIN_STATURE
_REST_HEAD_ANKLE = None  # the built-in human's rest (head − ankle) height, filled lazily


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
    diagnostics : dict — JSON-ready details (measured height, scores, clusters, seconds)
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
    return float(sum(local(body.model, lik, P, t, rng, n=n_loc // 2, layers=4)[1] for P, t in zip(clouds, body.poses)))


# --------------------------------------------------------------------------- entry point
def initialise(points_frames, *, rng: np.random.Generator, skin: str = "full", camera_centre=None,
               up: str | None = None, frames: int = 5, n_particles: int = 500, layers: int = 10,
               search_points: int = 600, refine: bool = True, source: str | None = None,
               fit_points: int = 400, fit_iterations: int = 20, restarts: int = 2) -> Initialisation:
    """Body size, place and pose of the person in the first frames of a sequence.

    Parameters
    ----------
    points_frames : sequence of (K_t, 3) clouds, metres (the first ``frames`` are used)
    rng : numpy.random.Generator
    skin : "half" (one camera at ``camera_centre``) or "full" (fused clouds: every side seen)
    camera_centre : (3,) metres in the input frame (needed by the half skin), or None
    up : None (find it), or "y", "z", "-y", "-z"
    frames : how many first frames to use (≥ 1)
    n_particles, layers : the global anneal's size (see the module docstring)
    search_points : points a frame the search works on (voxel-downsampled)
    refine : refine the body size over the frames (else the measured height alone)
    fit_points, fit_iterations : points a frame and solver iterations of the bone-length fit
        (:func:`artrack.initialisation.body_fit.fit_body`)
    restarts : independent pose searches per heading hypothesis (the best kept); 1 halves the search's
        largest stage, but then chose the wrong sense on a simulated stranger (docs/strangers.md)
    source : the file the clouds came from, for error messages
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
                                    search_points=search_points)
        up_vec, up_source = np.asarray(UP_AXES[up_name], float), "principal-axis"
    R = up_rotation(floor.normal if floor is not None else up_vec)
    floor_y = None if floor is None else float(floor.offset)  # n·x = d -> canonical y = d
    canon = [P @ R.T for P in raw]
    persons, info = [], None
    for t, P in enumerate(canon):
        C, inf = find_person(P, floor_y, f"{where} (frame {t})")
        persons.append(voxel_downsample(C, search_points))
        info = info or inf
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
    # global anneal over all headings, then the opposite half-turn of its answer
    X = draw_global(model, n_particles, centre, root_y, rng)
    tick = {"start": time.perf_counter() - t0}
    # one anneal over all headings, then one in each other quarter-turn of its answer; each hypothesis is
    # polished (limbs one by one, then a local anneal) and scored on frame 0; the two best are followed
    # through the first frames and the better sum wins
    ta, _ = anneal(model, lik, P0, draw_global(model, n_particles, centre, root_y, rng), rng, layers)
    iy = model.dof_index("pelvis.Ry")
    ya = float(ta[iy])
    psi = torso_heading(P0, ground, height0, ya)
    n_loc = max(60, (3 * n_particles) // 5)  # the polishing anneals' size, in proportion to the search's
    scored = []
    held = np.ones(model.n_dof, bool)
    held[iy] = False

    def search_sense(h, tries):
        """The best of ``tries`` independent searches with the heading held at ``h``: (frame-0 score, pose)."""
        out = []
        for _ in range(max(1, int(tries))):  # independent searches: one that misses a limb or the torso
            X = draw_global(model, n_particles // 2, centre, root_y, rng, heading=h, heading_spread=0.0)
            t, _ = anneal(model, lik, P0, X, rng, layers, mask=held)
            t, _ = limb_search(model, lik, P0, t, rng, n=n_loc // 2 + 10)
            t, _ = local(model, lik, P0, t, rng, n=n_loc, layers=6, mask=held)
            t, _, _ = limb_restarts(model, lik, P0, t, rng)
            t, _ = limb_search(model, lik, P0, t, rng, n=n_loc // 2 + 10)
            t, ll = local(model, lik, P0, t, rng, n=n_loc, layers=6, mask=held)
            out.append((ll, t))
        return max(out, key=lambda c: c[0])

    if psi is not None:
        # the hips' line fixes the heading up to a half-turn: both senses, each fitted with its heading held
        for h in (psi, psi + np.pi):
            scored.append(search_sense(h, restarts))
    else:
        cands = [ta]
        for q in (1, 2, 3):
            X = draw_global(model, n_particles // 2, centre, root_y, rng, heading=ya + q * np.pi / 2,
                             heading_spread=np.pi / 4)
            cands.append(anneal(model, lik, P0, X, rng, layers)[0])
        for t in cands:
            t, _ = limb_search(model, lik, P0, t, rng, n=n_loc // 2 + 10)
            t, _, _ = limb_restarts(model, lik, P0, t, rng)
            t, ll = local(model, lik, P0, t, rng, n=n_loc, layers=6)
            scored.append((ll, t))
    scored.sort(key=lambda c: -c[0])
    tick["global"] = time.perf_counter() - t0
    followed = [follow(model, lik, persons, t, rng, n=(2 * n_loc) // 3) for _, t in scored[:2]]
    best = int(np.argmax([f[1] for f in followed]))
    poses = followed[best][0]
    tick["hypotheses"] = time.perf_counter() - t0
    # how far the root travelled over the first frames (m a frame, horizontal, net): walking or standing
    ixz = [model.dof_index("pelvis.Tx"), model.dof_index("pelvis.Tz")]
    root_step = (float(np.linalg.norm(poses[-1][ixz] - poses[0][ixz]) / (len(poses) - 1))
                 if len(poses) > 1 else None)
    hyp = [{"heading_deg": float(np.rad2deg(t[model.dof_index("pelvis.Ry")])) % 360, "frame0": float(ll),
            "frames": float(followed[i][1]) if i < 2 else None} for i, (ll, t) in enumerate(scored)]
    sizes = {}
    height, arms, legs = height0, 1.0, 1.0
    check = sorted({0, len(persons) // 2, len(persons) - 1})
    if refine:
        def score(h):
            m = scaled_human(h)
            lk = lik_for(m)
            return sum(local(m, lk, persons[t], retarget(poses[t], model, m, floor_y), rng, n=(2 * n_loc) // 3)[1]
                       for t in check)

        grid = [float(np.clip(height0 * f, 0.95, 2.15)) for f in np.linspace(0.88, 1.12, 7)]
        s = [score(h) for h in grid]
        height = grid[int(np.argmax(s))]
        sizes["height"] = dict(zip([round(h, 3) for h in grid], [round(v, 1) for v in s]))
    tick["size"] = time.perf_counter() - t0
    final = scaled_human(height)
    start = retarget(poses[0], model, final, floor_y)
    if refine:
        # every bone length (left/right symmetric) and the poses of three frames, fitted jointly to the clouds
        # ... for each of the two best heading hypotheses (the front/back ambiguity: with every side of the
        # body seen, or a pose the built-in proportions fit badly, the search's ranking on the height-scaled
        # built-in can be wrong): each gets its own body, and the better fit over the frames wins
        frames_fit = [persons[t] for t in check]
        lik_start = lik_for(final)
        small_fit = [voxel_downsample(c, fit_points) for c in frames_fit]
        order = [best] + [i for i in range(len(followed)) if i != best]
        def fit_hypothesis(frame_poses, i):
            start_poses = np.array([local(final, lik_start, persons[t],
                                          retarget(frame_poses[t], model, final, floor_y), rng, n=n_loc // 2)[0]
                                    for t in check])
            body = fit_body(final, small_fit, start_poses, height, max_nfev=fit_iterations)
            return compare_fits(body, frames_fit, lik_for, rng, n_loc), i, body

        fits = [fit_hypothesis(followed[i][0], i) for i in order[:2]]
        fwd = [hands_forward(b.model, b.poses) for _, _, b in fits]
        n_pts = sum(len(c) for c in frames_fit)
        k, why = choose_sense([f[0] for f in fits], fwd, n_pts)
        second = None
        if len(fits) == 2 and why == "score" and fwd[1 - k] > fwd[k] + 0.02:
            # the score and the anatomy disagree (the losing sense has its hands in front, the winner behind):
            # the pose search is the weak part (a missed limb or torso costs more than the front/back
            # asymmetry gains), so the loser is searched again from scratch before the choice is final
            j = 1 - k
            h = float(followed[fits[j][1]][0][0][iy])
            t = search_sense(h, restarts)[1]
            again = fit_hypothesis(follow(model, lik, persons, t, rng, n=(2 * n_loc) // 3)[0], fits[j][1])
            second = {"hypothesis": fits[j][1], "score_before": round(fits[j][0], 1), "score": round(again[0], 1)}
            if again[0] > fits[j][0]:
                fits[j] = again
                fwd[j] = hands_forward(again[2].model, again[2].poses)
                k, why = choose_sense([f[0] for f in fits], fwd, n_pts)
        sizes["hypotheses"] = [{"hypothesis": i, "heading_deg": round(float(np.rad2deg(b.poses[0][iy])) % 360, 1),
                                "score": round(sc, 1), "hands_forward_m": round(w, 3)}
                               for (sc, i, b), w in zip(fits, fwd)]
        sizes["sense"] = {"kept": fits[k][1], "by": why, "searched_again": second}
        _, pick, body = fits[k]
        if pick != best:
            best, poses = pick, followed[pick][0]
        final, start = body.model, body.poses[0]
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
    theta0, ll0 = local(final, lik_final, P0, start, rng, n=n_loc, layers=6)
    theta0, ll0 = limb_search(final, lik_final, P0, theta0, rng, n=n_loc // 2 + 10)
    theta0, ll0, _ = limb_restarts(final, lik_final, P0, theta0, rng)
    theta0, ll0 = heading_sweep(final, lik_final, P0, theta0, rng, n=n_loc // 2)
    psi = torso_heading(P0, ground, stature(final), float(theta0[iy]))
    if psi is not None and abs(psi - theta0[iy]) <= np.deg2rad(45):
        theta0, ll0 = set_heading(final, lik_final, P0, theta0, psi, rng, n_loc)
    theta0 = final.clip(theta0)
    heading = float(np.mod(theta0[final.dof_index("pelvis.Ry")], 2 * np.pi))
    root_c = forward_kinematics(final, theta0[None, :])[0, 0]
    diag = {"measured_height_m": measured, "arm_factor": arms, "leg_factor": legs,
            "bone_factors": sizes.get("bones", {}).get("factors"), "root_step_m": root_step,
            "heading_hypotheses": hyp, "size_scores": sizes, "log_likelihood_frame0": ll0,
            "frames_used": len(persons), "search_points": int(len(P0)),
            "floor_inliers": None if floor is None else floor.inliers,
            "clusters_frame0": info["clusters"] if info else [], "stage_seconds": tick, "up_sense": up_diag,
            "seconds": time.perf_counter() - t0}
    return Initialisation(model=final, theta0=theta0, rotation=R, up_axis=up_name, up_source=up_source,
                          floor_height=floor_y, height=stature(final), heading=heading, root=R.T @ root_c,
                          skin=skin, diagnostics=diag)
