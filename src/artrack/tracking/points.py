"""Tracking point clouds: a person nobody recorded, clouds from a known start, and live, one frame at a time.

:func:`track_points` is what ``artrack track --points FILE`` does without
``--init``:

1. every frame is voxel-downsampled to about ``max_points`` points
   (:func:`artrack.initialisation.person.voxel_downsample`, default 1500);
2. :func:`artrack.initialisation.start.initialise` finds the floor, the up
   axis, the person, its height and its pose at frame 0;
3. the clouds are turned into the canonical frame (+Y up; the identity for
   Y-up data) and the floor's points (within 3 cm of it) are dropped;
4. the skin: ``"half"`` when a camera centre is known (one camera: the
   paper's half-cylinders), else ``"full"`` (fused multi-camera clouds see
   every side); ``skin=`` overrides;
5. the prior comes from ``config``'s source, by default the bundled **two
   regimes** (:func:`artrack.priors.library.regimes.default_regimes`, as for
   ``artrack track CLIP.bvh``): "standing" (the recordings' in-place
   stretches, per-limb spread, the random walk) or "moving" (a velocity on the
   root and the legs), chosen from the clouds' speed, never from a recording.
   With another library and no dynamics given, the dynamics are the random
   walk when the root moved less than :data:`WALKING_SPEED` over the
   initialisation's frames, else the library's constant velocity.
   ``learn_from`` (another clip), ``library`` or ``dynamics`` override them;
6. :func:`artrack.tracking.run.run_tracking` tracks from frame 0 with
   ``config`` (default ``TrackConfig()``, ``artrack track``'s). Its metrics
   carry the ground-truth-free fit measure (share of points near the skin,
   mean distance) of every frame and the lost frames.

The tracker works in the canonical frame; the run is then turned back into the
clouds' own frame (``config.frame`` or ``frame=``: "input", the default, or
"canonical"; :func:`artrack.tracking.frames.in_frame`): estimate, truth,
points, camera centre and the angles' root. The metrics record the transform
(``coordinates.to_canonical`` (4, 4) and ``initialisation.rotation``:
``p_canonical = R p_input``). :func:`track_recorded` tracks clouds from a BVH
start pose (``--init``) in the clouds' frame, :class:`PointStream` one cloud at
a time (its estimates in the clouds' frame too, unless ``frame="canonical"``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import ArgumentError, short
from ..priors.library.speed import WALKING_SPEED
from .clip import Clip
from .config import TrackConfig
from .likelihood_settings import check_depth_noise
from .prior_source import resolve_library, resolve_prior_source
from .run import run_tracking
from .warmup import announcing_compilation

__all__ = ["track_points", "track_recorded", "tracker_from_points", "PointStream", "choose_skin", "stranger_dynamics",
           "WALKING_SPEED"]

# WALKING_SPEED (m/s, horizontal, net over the initialisation's frames), from which the person is taken to
# walk, is the regimes' (models/priors/speed.py): between a standing person's sway and the slowest walking


def _walks(root_step_m, frame_time: float) -> bool:
    """Whether the root's step over the start's frames (metres, None: unknown) is a walker's."""
    return root_step_m is not None and root_step_m / frame_time >= WALKING_SPEED


def stranger_dynamics(root_step_m, frame_time: float) -> str:
    """"random-walk" for a person standing (root speed under :data:`WALKING_SPEED`), else "constant-velocity"."""
    from ..priors.library.pooled import DEFAULT_DYNAMICS

    if root_step_m is None:
        return DEFAULT_DYNAMICS
    return DEFAULT_DYNAMICS if _walks(root_step_m, frame_time) else "random-walk"

def choose_skin(skin: str, camera_centre) -> str:
    """"half" or "full" from ``skin`` ("half", "full", "auto": half exactly when the camera centre is known)."""
    if skin not in ("half", "full", "auto"):
        raise ArgumentError(f"skin must be half, full or auto, got {short(skin)}")
    if skin == "auto":
        return "half" if camera_centre is not None else "full"
    if skin == "half" and camera_centre is None:
        raise ArgumentError("--skin half needs the camera centre, and the point clouds carry none")
    return skin


def _downsampled(frames, max_points):
    """``(k, clouds)``: the points a frame after voxel downsampling and the frames downsampled to it."""
    from ..initialisation.person import DEFAULT_MAX_POINTS, voxel_downsample

    k = DEFAULT_MAX_POINTS if max_points is None else int(max_points)
    if k < 50:
        raise ArgumentError(f"max_points (--max-points) must be at least 50, got {max_points}")
    return k, [voxel_downsample(np.asarray(f, float), k) if len(f) else np.zeros((0, 3)) for f in frames]


def _library_and_dynamics(config, library, dynamics, init, frame_time):
    """``(library, dynamics)`` of a stranger: ``library`` or ``config``'s source
    (:func:`~.prior_source.resolve_prior_source`; by default the bundled two regimes, which choose their own
    dynamics) and ``dynamics`` or ``config.dynamics``; for a library other than the regimes with no dynamics
    given, the dynamics from the root's motion over the start's frames (:func:`stranger_dynamics`)."""
    from ..priors.library.regimes import RegimeLibrary

    if library is None:
        if config.library == "clip":
            raise ArgumentError("library 'clip' (--learn-from-clip) needs a recording to learn from: clouds "
                                "alone come with none (give --init CLIP, or --fit-from CLIP, or a prior library)")
        config = replace(config, dynamics=None)
        _, library, _ = resolve_prior_source(config)
    else:
        library = resolve_library(library)
    if dynamics is None:
        dynamics = config.dynamics
    if dynamics is None and not isinstance(library, RegimeLibrary):
        dynamics = stranger_dynamics(init.diagnostics.get("root_step_m"), frame_time)
    return library, dynamics


def track_points(frames, *, config: TrackConfig | None = None, seed=0, skin: str = "auto", camera_centre=None,
                 up: str | None = None, max_points: int | None = None, init_frames: int = 5, truth=None,
                 name: str = "points", source: str | None = None, frame_time: float = 1.0 / 30.0,
                 init_options: dict | None = None, initialisation=None, learn_from: Clip | None = None,
                 library=None, dynamics: str | None = None, progress=None, depth_noise: float | None = None,
                 frame: str | None = None, person="largest"):
    """Initialise from the clouds alone, then track; returns ``(result, clip, initialisation)``.

    The result and the clip are in ``frame`` (default ``config.frame``: "input", the clouds' frame, or
    "canonical"); ``result.metrics["coordinates"]["to_canonical"]`` maps the input frame to the canonical one.

    Parameters
    ----------
    frames : list of (K_t, 3) clouds, metres, input frame
    config : the settings (default ``TrackConfig()``, what ``artrack track`` runs)
    seed : seed of the initialisation and the filter
    skin : "auto" (half with a camera centre, else full), "half" or "full"
    camera_centre : (3,) metres in the input frame, or None (unknown)
    up : None (find it) or "y", "z", "-y", "-z"
    max_points : points a frame after voxel downsampling (default
        :data:`artrack.initialisation.person.DEFAULT_MAX_POINTS`)
    init_frames : frames the initialisation looks at
    truth : (T, L, 3) end-effector positions in the input frame, optional (then E is measured)
    initialisation : an :class:`~artrack.initialisation.start.Initialisation` of these clouds to
        start from instead of searching again
    learn_from : a clip the prior is learned from (the paper's random walk) instead of the library
    library : None (the bundled two regimes, :func:`~artrack.priors.library.regimes.default_regimes`: standing
        or moving, chosen from the clouds), a :class:`~artrack.priors.library.pooled.PriorLibrary`,
        :class:`~artrack.priors.library.mixture.MixtureLibrary` or
        :class:`~artrack.priors.library.regimes.RegimeLibrary`, a path, or "default"
    dynamics : the library prior's dynamics (default: the regime's; for another library
        :func:`stranger_dynamics` of the root's motion over the initialisation's frames)
    depth_noise : the sensor's depth noise κ (1/m, σ_z = κ z²) or None (unknown): with a camera centre (the
        half skin) the likelihood weighs each point along its ray by it (``TrackConfig.rays``)
    frame : "input" or "canonical", or None (``config.frame``)
    person : which person of several the clouds hold (``artrack track --person``): "largest" (the default),
        "nearest" (to the camera centre, else the input frame's origin) or an index from the left
        (:mod:`artrack.initialisation.people`); only that person's points of each frame reach the filter and
        the fit measure. ``result.metrics["people"]`` says how many there were and which one was tracked.
    """
    from ..initialisation.people import parse_person, people_report, person_gate
    from ..initialisation.start import initialise
    from .frames import check_frame, in_frame

    config = TrackConfig() if config is None else config
    frame = check_frame(config.frame if frame is None else frame)
    depth_noise = check_depth_noise(depth_noise)
    frames = list(frames)
    if len(frames) < 2:
        raise ArgumentError(f"{source or name}: {len(frames)} frame(s); tracking needs at least 2")
    skin = choose_skin(skin, camera_centre)
    person = parse_person(person)
    k, small = _downsampled(frames, max_points)
    init_seq, track_seq = np.random.SeedSequence(seed).spawn(2)
    init = initialisation
    if init is None:
        with announcing_compilation("the start"):
            init = initialise(small, rng=np.random.default_rng(init_seq), skin=skin, camera_centre=camera_centre,
                              up=up, frames=init_frames, source=source or name, person=person,
                              **(init_options or {}))
    gate = person_gate(init)  # the tracked person's points of each frame (all of them when alone)
    small = [gate(f) for f in small]
    R = init.rotation
    tr = None if truth is None else np.asarray(truth, float) @ R.T
    clip = _canonical_clip(init, small, camera_centre, name=name, truth=tr, frame_time=frame_time, source=source,
                           skin=skin, depth_noise=depth_noise)
    if learn_from is not None:
        result = run_tracking(clip, config, track_seq, learn_from=learn_from, progress=progress,
                              initial_other=init.theta0_other)
    else:
        library, dynamics = _library_and_dynamics(config, library, dynamics, init, frame_time)
        result = run_tracking(clip, config, track_seq, library=library, dynamics=dynamics, progress=progress,
                              initial_other=init.theta0_other)
    d = init.diagnostics
    result.metrics["initialisation"] = {
        "height_m": init.height, "measured_height_m": d["measured_height_m"], "heading_deg":
        float(np.rad2deg(init.heading)), "root_m": [float(x) for x in init.root], "up_axis": init.up_axis,
        "up_source": init.up_source, "floor_height_m": init.floor_height, "rotation": R.tolist(),
        "arm_factor": d["arm_factor"], "leg_factor": d["leg_factor"], "bone_factors": d.get("bone_factors"),
        "root_step_m": d.get("root_step_m"),
        "seconds": d["seconds"], "sense": d.get("sense"),
        "max_points": k}
    if d.get("up_sense") is not None:
        result.metrics["initialisation"]["up_sense"] = d["up_sense"]
    people = people_report(init, gate)
    if people is not None:
        result.metrics["people"] = people
    result, clip = in_frame(result, clip, R, frame)
    return result, clip, init


def _canonical_clip(init, clouds, camera_centre, *, name, truth, frame_time, source, skin, depth_noise) -> Clip:
    """The clip of ``clouds`` (input frame) in ``init``'s canonical frame, started at its pose: the points and
    the camera centre (origin when unknown) turned by ``init.rotation``; ``truth`` already turned or None."""
    centre = np.zeros(3) if camera_centre is None else init.rotation @ np.asarray(camera_centre, float).reshape(3)
    return Clip(name=name, model=init.model, theta=init.theta0[None, :], truth=truth, fit_residual_m=0.0,
                points=[init.canonical_points(f) for f in clouds], camera=None, camera_centre=centre,
                frame_time=frame_time, source=source, recorded=None, skin=skin, depth_noise=depth_noise)


def tracker_from_points(frames, *, config: TrackConfig | None = None, seed=0, skin: str = "auto",
                        camera_centre=None, up: str | None = None, max_points: int | None = None,
                        init_frames: int = 5, frame_time: float = 1.0 / 30.0, library=None,
                        dynamics: str | None = None, source: str | None = None, init_options: dict | None = None,
                        depth_noise: float | None = None, person="largest"):
    """A particle filter for a person nobody recorded, built from the first frames' clouds alone.

    The Python API's counterpart of ``artrack track --points FILE`` without ``--init`` (the
    ``Tracker.from_points`` of issue 10, here because it needs this layer's prior and dynamics choice;
    :class:`~artrack.filter.tracker.Tracker` stays below the experiments): the model, its start pose (the
    filter's particles at frame 0), the skin and the prior are chosen as :func:`track_points` chooses them.
    Returns ``(tracker, initialisation)``. Feed the following frames as
    ``tracker.step(initialisation.canonical_points(voxel_downsample(cloud, max_points)))``
    (:func:`artrack.initialisation.person.voxel_downsample`); estimates are in the canonical frame
    (``positions @ initialisation.rotation`` is the input frame). With several people in the clouds,
    ``person`` chooses whom (as for :func:`track_points`), and the frames fed should be that person's
    points only: :class:`PointStream` does both (its gate: :func:`artrack.initialisation.people.person_gate`).

    ``frames``: at least the first ``init_frames`` clouds (K_t, 3), metres, input frame; the other
    arguments as for :func:`track_points`. The likelihood is :func:`track_points`'s: the skin's head measured
    on the first cloud (``config.head``), given ``depth_noise`` and the half skin, the rays weighed by it
    (``config.rays``), and the library's trunk prior in the weights (``config.trunk``).
    """
    from ..initialisation.start import initialise
    from ..priors.library.regimes import RegimeLibrary
    from .likelihood_settings import head_extension, kernel_precision, ray_noise, trunk_prior, weigh_trunk
    from .run import make_likelihood, make_tracker

    config = TrackConfig() if config is None else config
    depth_noise = check_depth_noise(depth_noise)
    frames = list(frames)
    if not frames:
        raise ArgumentError(f"{source or 'the point clouds'}: no frames to start from")
    skin = choose_skin(skin, camera_centre)
    _, small = _downsampled(frames[:init_frames], max_points)
    init_seq, track_seq = np.random.SeedSequence(seed).spawn(2)
    with announcing_compilation("the start"):
        init = initialise(small, rng=np.random.default_rng(init_seq), skin=skin, camera_centre=camera_centre, up=up,
                          frames=init_frames, source=source, person=person, **(init_options or {}))
    library, dynamics = _library_and_dynamics(config, library, dynamics, init, frame_time)
    from ..initialisation.facing import keep_both_senses
    from ..initialisation.people import person_gate

    # the clip track_points would track (the start's frames, the person's points, canonical): for the
    # regime, the likelihood's choices and the start velocity
    gate = person_gate(init)
    first = _canonical_clip(init, [gate(f) for f in small], camera_centre, name=source or "points", truth=None,
                            frame_time=frame_time, source=source, skin=skin, depth_noise=depth_noise)
    if isinstance(library, RegimeLibrary) and library.choice != "mixture":
        # two regimes, for a tracker that sees one frame at a time: chosen as run_tracking chooses (the
        # library's rule on the person's clouds), from the start's frames
        chosen = library.choose(init.model, first.points, frame_time)
        init.diagnostics["regime"] = {**chosen, "chosen_from": "the start's frames"}  # for metrics.json
        library, dynamics = library.select(chosen["regime"], dynamics)
    prior = library.make_prior(config.prior, init.model, solver=config.solver, scale=config.scale or None,
                               dynamics=dynamics, frame_time=frame_time)
    likelihood = make_likelihood(first, config.sigma, config.tau, head_extension(first, config, library),
                                 ray_noise(first, config, library), kernel_precision(config, library))
    start = init.model.clip(init.theta0)
    likelihood = weigh_trunk(likelihood, trunk_prior(config, library, start=start, model=init.model), init.model)
    tracker = make_tracker(init.model, prior, likelihood, config, np.random.default_rng(track_seq), start,
                           frame_time)
    keep_both_senses(tracker, init.theta0_other)  # a front/back the start could not decide: both senses
    if config.start_velocity and tracker.state is not None and len(first.points) > 1:
        from ..priors.state.start import start_velocity  # as run_tracking: the speed from the first two clouds

        tracker.state = start_velocity(prior, tracker.state, first.points[0], first.points[1])
    return tracker, init


def track_recorded(sequence, init, *, config: TrackConfig | None = None, seed=0, init_frame: int = 0,
                   frames: int | None = None, fit_from=None, depth_noise: float | None = None, progress=None):
    """Track recorded point clouds started from frame ``init_frame`` of the recording ``init``; returns
    ``(result, clip)``.

    What ``artrack track --points FILE --init CLIP.bvh`` does: ``init`` (a path or
    :class:`~artrack.core.motion.Motion`) gives the tracking model and the start pose, and, with
    ``config.library == "clip"``, the prior's variances (the paper's protocol); ``fit_from`` (a path or
    Motion) learns them from another recording; otherwise they come from ``config``'s prior library.
    ``sequence``: a :class:`~artrack.io.pointclouds.PointCloudSequence` (its first ``frames`` frames).
    Positions are in the clouds' frame (the recording's model is placed there by its start pose).
    """
    from .clip import prepare_clip, recorded_clip

    config = TrackConfig() if config is None else config
    if frames is not None:
        sequence.frames = sequence.frames[:frames]
        if sequence.truth is not None:
            sequence.truth = sequence.truth[:frames]
    clip, learn = recorded_clip(sequence, init, init_frame, depth_noise=depth_noise)
    fit = None if fit_from is None else prepare_clip(fit_from, simulate=False)
    learn_from, library, dynamics = resolve_prior_source(config, learn_from=fit, clip=learn)
    result = run_tracking(clip, config, seed, learn_from=learn_from, library=library, dynamics=dynamics,
                          progress=progress)
    return result, clip


class PointStream:
    """Live tracking from point clouds, one frame at a time, with ``artrack track``'s defaults.

    ``PointStream(first_frames)`` starts from the first clouds alone (:func:`tracker_from_points`: the
    person, its size and its pose at frame 0, the skin, the prior); :meth:`push` tracks one more cloud and
    returns its :class:`~artrack.filter.tracker.Estimate` with ``positions`` (J, 3) in the frame of the
    clouds given (the tracker works in its canonical Y-up frame: :attr:`rotation` maps input to canonical,
    ``p_canonical = rotation @ p_input``); ``frame="canonical"`` (or ``config.frame``) returns them in the
    canonical frame instead, as ``artrack track --frame canonical`` writes them. With several people in the
    clouds, ``person`` ("largest", the default, "nearest" or an index from the left, as for
    :func:`track_points`) is tracked, and each pushed cloud is cut to that person's points first
    (:meth:`select`; :attr:`people` says whom the start found). The other keywords are
    :func:`tracker_from_points`'s.

    >>> stream = PointStream(clouds[:5], seed=0)              # doctest: +SKIP
    >>> for cloud in camera: pose = stream.push(cloud)        # doctest: +SKIP
    """

    def __init__(self, first_frames, *, config: TrackConfig | None = None, seed=0, max_points: int | None = None,
                 frame: str | None = None, person="largest", **options):
        from ..initialisation.people import parse_person, person_gate
        from .frames import check_frame

        self.config = TrackConfig() if config is None else config
        #: "input" (positions in the clouds' frame) or "canonical"
        self.frame = check_frame(self.config.frame if frame is None else frame)
        self.max_points, _ = _downsampled([], max_points)
        self.tracker, self.initialisation = tracker_from_points(first_frames, config=self.config, seed=seed,
                                                                max_points=max_points, person=parse_person(person),
                                                                **options)
        #: the tracked person's points of each cloud, in turn (every point while the person is alone)
        self.gate = person_gate(self.initialisation)
        #: the last cloud tracked, downsampled and cut to the person (input frame)
        self.last_cloud = np.zeros((0, 3))
        self.frames = 0

    @property
    def people(self) -> dict | None:
        """How many people the start found and which one is tracked (``metrics.json``'s ``people``)."""
        from ..initialisation.people import people_report

        return people_report(self.initialisation, self.gate)

    def select(self, cloud) -> np.ndarray:
        """The tracked person's points of the next cloud (K, 3) (input frame, already downsampled): the
        gate follows the people from one call to the next, so call it once a frame, in order (:meth:`push`
        does)."""
        return self.gate(np.asarray(cloud, dtype=np.float64).reshape(-1, 3))

    @property
    def rotation(self) -> np.ndarray:
        """(3, 3): the input frame's coordinates to the tracker's canonical ones."""
        return self.initialisation.rotation

    @property
    def to_canonical(self) -> np.ndarray:
        """(4, 4): the input frame's homogeneous coordinates to the canonical ones (as ``estimate.npz`` holds)."""
        from .frames import homogeneous

        return homogeneous(self.rotation)

    @property
    def model(self):
        """The tracking skeleton fitted to this person."""
        return self.initialisation.model

    def push(self, cloud):
        """Track the next cloud ``(K, 3)`` metres (input frame); returns its estimate, positions in the input
        frame (in the canonical one with ``frame="canonical"``). An empty or all-NaN cloud carries no evidence
        (the particles are only predicted)."""
        from dataclasses import replace as _replace

        from ..initialisation.person import voxel_downsample

        pts = np.asarray(cloud, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ArgumentError(f"a cloud must have shape (K, 3), got {pts.shape}")
        small = voxel_downsample(pts, self.max_points) if len(pts) else np.zeros((0, 3))
        self.last_cloud = small = self.select(small)
        est = self.tracker.step(self.initialisation.canonical_points(small))
        self.frames += 1
        if self.frame == "canonical":
            return est
        return _replace(est, positions=est.positions @ self.rotation)
