"""One tracking experiment, end to end: clip -> simulated camera -> filter -> metrics.

This is what ``artrack track``, ``artrack demo`` and every run of a sweep do
(paper Sec. 5, with real motion capture as ground truth):

1. :func:`prepare_clip` reads the recording (or takes the built-in motion),
   builds the tracking model, fits its angles to every frame
   (:func:`artrack.fit_angles`), and simulates the stereo camera's point
   cloud of every frame from the *recorded* body (the recorded joint
   positions, dressed in a body surface that is not the tracker's skin). The sensor has its own seed, so
   every trial of a sweep sees the same data, as in the paper.
2. :func:`learn_prior` learns the chosen prior's diagonal variances from the
   clip's ground truth (or another clip's): fitted angles for the angular
   prior, recorded end-effector positions for the spatial priors.
3. :func:`run_tracking` starts the filter at the fitted pose of the first
   frame, tracks every following frame, and measures E and S (Eqs. 10-11)
   against the recorded end-effector positions over the tracked frames (the
   first frame, which is given, is excluded).

The prepared clip is plain data (picklable), so a sweep prepares it once and
sends it to every worker.
"""

from __future__ import annotations

import os
import time
import warnings
from dataclasses import asdict, dataclass, field

import numpy as np

from ..filter import Tracker, check_options
from ..filter.annealed import ALPHA, SHRINK
from ..core.humans import LIMB_GROUPS, default_motion, ground_truth_positions
from ..io.bvh import Motion, read_bvh
from ..core.kinematics import forward_kinematics
from ..metrics import evaluate, smoothness
from ..core.skeleton import Skeleton
from ..errors import ArgumentError
from .fit_measure import fit_measure
from .likelihood_settings import (check_depth_noise, head_extension, ray_noise, sequence_depth_noise, trunk_prior,
                                  weigh_trunk)

__all__ = ["Clip", "TrackConfig", "TrackResult", "prepare_clip", "learn_prior", "run_tracking", "resolve_library",
           "PRIOR_NAMES", "PAPER_PRIORS", "DEFAULT_PARTICLES", "OutOfViewWarning", "user_config", "USER_LAYERS",
           "USER_RECOVERY", "make_tracker", "make_likelihood",
           # re-exported from .likelihood_settings
           "head_extension", "ray_noise", "sequence_depth_noise", "check_depth_noise", "trunk_prior",
           "weigh_trunk"]

#: every prior a run can use; a sweep's seeds use the index here, so new priors go at the END
#: (the seeds of every existing run stay as they were)
PRIOR_NAMES = ("angular", "projected", "tangent", "brownian")
#: the paper's three priors (its claims compare these; a sweep runs them by default)
PAPER_PRIORS = PRIOR_NAMES[:3]
DEFAULT_PARTICLES = 500
#: annealed layers of a user's track (``artrack track``, :func:`user_config`), of a BVH clip and of recorded
#: clouds alike; :class:`TrackConfig` itself keeps the paper's 1. Measured leave-one-clip-out (projected prior,
#: 500 particles, whole clips, seeds 0-2) 3 layers beat 1 on walk-turn-left, walk, 131_01, punch and
#: wave-left-hand by 0.7-3 cm and lose 2 cm on run, at about 3 times the time a frame (issue 11's note)
USER_LAYERS = 3
#: whether a user's track searches the best particle again part by part every frame
#: (:class:`artrack.filter.recovery.BodyPartRecovery`); the paper's filter does not
USER_RECOVERY = True


class OutOfViewWarning(UserWarning):
    """Some of the subject's recorded points lie outside the simulated camera's image."""


@dataclass(frozen=True, eq=False)
class Clip:
    """A recording made ready for tracking.

    Attributes
    ----------
    name : str — the clip's name (file stem, or ``"default"``)
    model : Skeleton — the tracking model
    theta : (T, D) — fitted model angles of every frame (the angular ground truth)
    truth : (T, L, 3) metres — recorded positions of the model's end-effectors
    fit_residual_m : float — mean distance between the fitted and recorded end-effectors
    points : list of T arrays (K_t, 3) metres — the simulated camera's point clouds
    camera : the :class:`artrack.simulation.sensor.StereoCamera` that saw them (None for recorded data)
    camera_centre : (3,) metres — the camera's optical centre (the skin's visible side faces it)
    frame_time : float seconds
    source : path of the BVH file, or None for the built-in motion
    recorded : Motion — the recording itself (its full skeleton and angles), or None
    placement : where the simulated camera stands (:func:`artrack.simulation.framing.frame_path`), or None
    visible : (T,) fraction of the recorded points inside the camera's image per frame, or None
    skin : "half" (one camera at ``camera_centre``) or "full" (fused clouds, no single viewpoint)
    depth_noise : the sensor's depth noise κ (1/m, σ_z = κ z²) when it is known without a camera model (a
        recorded cloud's sensor), or None (the camera model's, or unknown)
    """

    name: str
    model: Skeleton
    theta: np.ndarray
    truth: np.ndarray
    fit_residual_m: float
    points: list
    camera: object
    camera_centre: np.ndarray
    frame_time: float
    source: str | None
    recorded: Motion
    placement: dict | None = None
    visible: np.ndarray | None = None
    skin: str = "half"
    depth_noise: float | None = None

    @property
    def n_frames(self) -> int:
        return len(self.points) if self.points else self.theta.shape[0]


#: TrackConfig.head: the skin's head ("joint": the paper's; "measured": from the first cloud; "auto")
HEADS = ("auto", "joint", "measured")
#: TrackConfig.rays: the likelihood's depth noise along each point's ray ("off": the paper's distance;
#: "camera": the clip's camera model's; "auto")
RAYS = ("auto", "camera", "off")
#: TrackConfig.trunk: the static prior on the torso's angles against the pelvis (and the hips' abduction and
#: twist) in the filter's weights
#: ("off": the paper's weights; "on": the library's or the learned-from clip's; "auto")
TRUNKS = ("auto", "on", "off")
#: TrackConfig.stance: where the trunk prior's hip means come from ("library": the recordings'; "start": the
#: start pose's, the subject's own stance)
STANCES = ("library", "start")


@dataclass(frozen=True)
class TrackConfig:
    """Settings of one tracking run (everything but the data and the seed).

    ``scale`` maps end-effector names (spatial priors) or DoF names (angular
    prior) to factors on their standard deviation — the paper's Sec. 6
    "motion-specific knowledge", e.g. ``{"l_ankle": 0.1, "r_ankle": 0.1}``.

    ``sigma`` and ``tau`` (metres) are the likelihood's noise scale and
    threshold *as the filter uses them*: 10 cm and 25 cm, a tempered version
    of the sensor-level defaults (3 cm, 10 cm of
    :mod:`artrack.observation.likelihood`). The 1000 points of a frame are far from
    independent — the mismatch between the true body and the cylinder skin is
    shared by neighbouring points — so the sensor-level σ makes the weights
    collapse onto one particle (mean ESS 1-3 of 500 particles on the shared
    clips) and the filter degenerates into a greedy search; a wide τ lets a
    limb the filter drifted from still pull the particles back. Measured with
    500 particles, 2 seeds: on wave-both-hands the projected prior's error
    fell from 6.4 to 2.9 cm (angular 2.4 either way) and the mean ESS rose to
    ~190; on punch the errors stayed at 6.6-7.3 cm for all priors.

    ``layers`` > 1 searches within every frame by annealed layers (:mod:`artrack.filter.annealed`:
    ``anneal_alpha`` the surviving share, ``anneal_shrink`` the diffusion's factor per layer); 1 is the
    paper's filter; ``anneal_partitioned`` makes the layers search the root's and legs' DoFs, then the
    others, in turn (:func:`artrack.filter.annealed.body_partitions`).

    ``start_velocity``: a second-order prior's first root velocities are drawn given the displacement of
    the first two clouds (:mod:`artrack.priors.state.start`); False keeps the library's zero-mean draw.
    A first-order prior (the paper's) has no velocity and is unaffected.

    ``recovery``: after weighing, the best particle is searched again part by part (torso, then each limb)
    against the frame's points, and the result replaces the worst particle
    (:class:`artrack.filter.recovery.BodyPartRecovery`); off in the paper's protocol.

    ``head``: how far the skin reaches beyond the recorded head point (a BVH "head" joint is not the top of
    the head; :func:`artrack.observation.likelihood.measure_head_extension`): "joint" (the paper's skin, ending at
    the point), "measured" (from the first cloud at the initial pose) or "auto" (measured when the prior
    comes from a library, the paper's skin when it is learned from a clip: the paper's protocol unchanged).

    ``rays``: whether the likelihood weighs each point's residual along its camera ray by the camera's depth
    noise σ_z = κ z² (:mod:`artrack.observation.likelihood`, "Depth noise along the ray"; κ from the clip's
    camera, :attr:`artrack.simulation.sensor.StereoCamera.depth_noise`): "off" (the paper's Euclidean distance),
    "camera" (always, when the clip has a camera model) or "auto" (as "camera" when the prior comes from a
    library, "off" when it is learned from the clip: the paper's protocol unchanged).

    ``trunk``: whether the filter weighs particles by the likelihood times a static Gaussian on the torso's
    angles against the pelvis and the hips' abduction and twist, learned from the recordings
    (:mod:`artrack.priors.trunk`: the cloud cannot tell a tilted pelvis under a bent torso from an
    upright one, nor see a thigh's twist): "off" (the paper's weights), "on"
    (the library's, or fitted to the clip the variances are learned from) or "auto" (the library's when the
    prior comes from a library that has one, off when it is learned from the clip).

    ``stance``: where that prior's means of the hips' abduction and twist come from: "library" (the
    recordings' pooled means, the default) or "start" (the start pose's, the subject's own stance: a
    walker's legs swing nearer each other than a kicker's stand; :func:`artrack.priors.trunk.at_stance`).
    The spine's means and every spread are the recordings' either way. Measured leave-one-clip-out (README,
    "The hips' stance"): "start" brings the 8 m walk at 500 particles from 10.40 to 9.77 cm (seeds 0-15) but
    costs the eleven clips' mean at 250 particles 4.16 -> 4.41 cm (seeds 0-3), so it is an option.
    """

    prior: str = "projected"
    particles: int = DEFAULT_PARTICLES
    solver: str | None = None
    resampling: str = "systematic"
    ess_threshold: float = 1.0
    estimator: str = "angles"
    sigma: float = 0.10
    tau: float = 0.25
    scale: dict = field(default_factory=dict)
    layers: int = 1
    anneal_alpha: float = ALPHA
    anneal_shrink: float = SHRINK
    start_velocity: bool = True
    anneal_partitioned: bool = False
    recovery: bool = False
    head: str = "auto"
    rays: str = "auto"
    trunk: str = "auto"
    stance: str = "library"

    def __post_init__(self):
        if self.head not in HEADS:
            raise ArgumentError(f"head must be one of {', '.join(HEADS)}, got {self.head!r}")
        if self.trunk not in TRUNKS:
            raise ArgumentError(f"trunk must be one of {', '.join(TRUNKS)}, got {self.trunk!r}")
        if self.stance not in STANCES:
            raise ArgumentError(f"stance must be one of {', '.join(STANCES)}, got {self.stance!r}")
        if self.rays not in RAYS:
            raise ArgumentError(f"rays must be one of {', '.join(RAYS)}, got {self.rays!r}")
        if self.prior not in PRIOR_NAMES:
            raise ArgumentError(f"prior must be one of {', '.join(PRIOR_NAMES)}, got {self.prior!r}")
        from .resources import MAX_PARTICLES, check_count, check_sigma_tau  # physical ranges, in one place

        check_count(self.particles, "particles", MAX_PARTICLES)
        check_sigma_tau(self.sigma, self.tau)
        check_options(self.resampling, self.ess_threshold, self.estimator)
        from ..filter.annealed import AnnealSettings

        AnnealSettings(self.layers, self.anneal_alpha, self.anneal_shrink)
        if self.solver is not None:
            from ..manifold.projection import SOLVERS
            if self.solver not in SOLVERS:
                raise ArgumentError(f"solver must be one of {SOLVERS}, got {self.solver!r}")
        from ..priors.learning import _check_factor

        for k, v in self.scale.items():
            _check_factor(k, v)


@dataclass(frozen=True, eq=False)
class TrackResult:
    """Everything a run produced; ``metrics`` is JSON-ready."""

    config: TrackConfig
    clip_name: str
    seed: int | None
    metrics: dict
    theta: np.ndarray          # (T, D) estimates; row 0 is the given initial pose
    positions: np.ndarray      # (T, J, 3) every model point at the estimate
    truth: np.ndarray          # (T, L, 3)
    ess: np.ndarray            # (T-1,)
    log_likelihood: np.ndarray  # (T-1,)
    stage_seconds: dict        # stage -> (T-1,) seconds
    error_per_frame: np.ndarray  # (T-1,) metres
    per_limb_error_per_frame: dict
    fit_share: np.ndarray | None = None     # (T-1,) share of points within FIT_NEAR of the skin
    fit_distance: np.ndarray | None = None  # (T-1,) mean point-to-skin distance, metres
    lost: np.ndarray | None = None          # (T-1,) bool: the model explains almost none of the points


def _load_motion(bvh) -> Motion:
    if bvh is None:
        return default_motion()
    if isinstance(bvh, Motion):
        return bvh
    return read_bvh(bvh)


def prepare_clip(bvh=None, frames: int | None = None, *, points: int = 1000, sensor_seed: int = 0,
                 start: int = 0, camera=None, sensor_options: dict | None = None, fit_options: dict | None = None,
                 simulate: bool = True, frame_step: int = 1, depth_noise: float = 1.0, occlusion=None) -> Clip:
    """Read, fit and film a clip.

    Parameters
    ----------
    bvh : path, Motion or None (the built-in motion)
    frames : number of frames to use from ``start`` (None: all)
    points : K, points a frame after subsampling
    sensor_seed : seed of the simulated camera (noise, drop-outs, outliers)
    camera : a :class:`artrack.simulation.sensor.StereoCamera`; default 3 m in front of
        the subject at chest height, facing it, or beside the path when that camera would not see
        every frame (:func:`artrack.simulation.framing.frame_path`; ``clip.placement`` says where)
    sensor_options : keywords for :func:`artrack.simulation.sensor.simulate_sequence`
    fit_options : keywords for :func:`artrack.fit_angles`
    simulate : False skips the camera (a clip to learn variances from only)
    frame_step, depth_noise, occlusion : the regimes of :mod:`artrack.simulation.perturbations` — keep
        every ``frame_step``-th frame (``frames`` counts the frames kept), multiply the camera's
        disparity noise by ``depth_noise``, hide half the body over the ``(start, stop)`` fractions
        of the clip given as ``occlusion``
    """
    from ..simulation.perturbations import occlude, parse_occlusion
    from ..manifold.fitting import fit_angles, model_for
    from ..simulation.sensor import simulate_sequence

    motion = _load_motion(bvh)
    if frames is not None and int(frames) < 2:
        raise ArgumentError(f"frames must be at least 2 (one to start from, one to track), got {frames}")
    if not 0 <= start < motion.n_frames:
        raise ArgumentError(f"start frame {start} is outside the clip's {motion.n_frames} frames")
    if int(frame_step) != frame_step or frame_step < 1:
        raise ArgumentError(f"frame_step must be a positive integer, got {frame_step!r}")
    if not (np.isfinite(depth_noise) and depth_noise >= 0):
        raise ArgumentError(f"depth_noise must be a finite factor >= 0, got {depth_noise!r}")
    window = parse_occlusion(occlusion)
    step = int(frame_step)
    stop = motion.n_frames if frames is None else min(motion.n_frames, start + step * (int(frames) - 1) + 1)
    motion = motion.slice(start, stop, step)
    if motion.n_frames < 2:
        raise ArgumentError(f"the clip has {motion.n_frames} frame(s); tracking needs at least 2")
    model = model_for(motion)  # the built-in motion is already on the tracking model
    truth_all = ground_truth_positions(motion, model)
    truth = truth_all[:, model.end_effectors]
    if motion.skeleton is model:
        theta, residual = motion.theta.copy(), 0.0
    else:
        fit = fit_angles(motion, model, **(fit_options or {}))
        theta, residual = fit.theta, float(fit.residual_m)
    if simulate:
        # The camera films the *recorded* body: the recorded positions of the
        # model's points dressed in the sensor's own surface (capsules thicker
        # than the tracker's skin, a head sphere, an ellipsoid torso), so the
        # tracker is never judged against its own skin model.
        from ..simulation.framing import frame_path, visible_fraction

        if camera is None:
            # in front of the subject, or beside the path when that camera would lose it
            camera, placement = frame_path(truth_all, model.joint_names)
        else:
            placement = {"mode": "given", "position": np.asarray(camera.centre, float).tolist()}
        visible = visible_fraction(camera, truth_all)
        if depth_noise != 1.0:
            camera = camera.replace(sigma_disparity=camera.sigma_disparity * float(depth_noise))
        clouds = simulate_sequence(model, None, camera, np.random.SeedSequence(sensor_seed), points,
                                   positions=truth_all, **(sensor_options or {}))
        clouds = occlude(clouds, camera, truth_all, window)
        centre = np.asarray(camera.centre, float)
    else:
        clouds, camera, centre, placement, visible = [], None, np.zeros(3), None, None
    name = "default" if motion.source is None else os.path.splitext(os.path.basename(motion.source))[0]
    return Clip(name=name, model=model, theta=theta, truth=truth, fit_residual_m=residual, points=clouds,
                camera=camera, camera_centre=centre, frame_time=motion.frame_time, source=motion.source, recorded=motion,
                placement=placement, visible=visible)


def recorded_clip(sequence, init, init_frame: int = 0, camera_centre=None, depth_noise: float | None = None) -> tuple:
    """A clip of recorded point clouds, started from frame ``init_frame`` of the BVH ``init``.

    Parameters
    ----------
    sequence : :class:`artrack.io.pointclouds.PointCloudSequence`
    init : path or Motion — the recording that gives the model, the initial
        pose and (by default) the prior's variances
    camera_centre : (3,) metres; default the sequence's camera, else the origin
        (point clouds in the camera's own frame)
    depth_noise : the sensor's depth noise κ (1/m, σ_z = κ z²), or None (the file's camera's,
        :func:`sequence_depth_noise`, else unknown): ``Clip.depth_noise``

    Returns ``(clip, learn_clip)``: the clip to track, and the fitted
    recording to learn the prior from. The clip's ``truth`` is the sequence's
    recorded joints when it has them under the model's ground-truth names,
    else None (then only smoothness is measured).
    """
    learn = prepare_clip(init, simulate=False)
    if not 0 <= init_frame < learn.n_frames:
        raise ArgumentError(f"--init-frame {init_frame} is outside the {learn.n_frames} frames of {init}")
    if len(sequence) < 2:
        raise ArgumentError(f"the point-cloud sequence has {len(sequence)} frame(s); tracking needs at least 2")
    if camera_centre is None:
        camera_centre = sequence.camera_centre if sequence.camera_centre is not None else np.zeros(3)
    centre = np.asarray(camera_centre, float).reshape(3)
    truth = None
    if sequence.truth is not None and sequence.truth_names is not None:
        names = list(sequence.truth_names)
        # the truth may be named after the model's points (as `artrack simulate`
        # writes it) or after the recorded joints they stand for
        for wanted in ([learn.model.joint_names[i] for i in learn.model.end_effectors],
                       [learn.model.ground_truth[i] for i in learn.model.end_effectors]):
            if all(w in names for w in wanted):
                truth = np.asarray(sequence.truth)[:, [names.index(w) for w in wanted]]
                break
    name = os.path.splitext(os.path.basename(str(sequence.source or "points")))[0]
    clip = Clip(name=name, model=learn.model, theta=learn.theta[init_frame:init_frame + 1], truth=truth,
                fit_residual_m=learn.fit_residual_m, points=list(sequence.frames), camera=None,
                camera_centre=centre, frame_time=sequence.frame_time, source=sequence.source,
                recorded=learn.recorded,
                depth_noise=sequence_depth_noise(sequence) if depth_noise is None else check_depth_noise(depth_noise))
    return clip, learn


def resolve_library(library):
    """A :class:`~artrack.priors.library.pooled.PriorLibrary`, a
    :class:`~artrack.priors.library.mixture.MixtureLibrary`, a :class:`~artrack.priors.state.limbscale.PerLimbLibrary`
    or a :class:`~artrack.priors.library.regimes.RegimeLibrary` from itself, a path, or ``"default"`` (the bundled source of :data:`~artrack.priors.library.mixture.DEFAULT_KIND`)."""
    from ..priors.library.pooled import PriorLibrary
    from ..priors.library.per_limb import PerLimbLibrary
    from ..priors.library.mixture import MixtureLibrary
    from ..priors.library.files import default_prior_library, load_prior_library as load_library
    from ..priors.library.regimes import RegimeLibrary

    if isinstance(library, (PriorLibrary, MixtureLibrary, PerLimbLibrary, RegimeLibrary)):
        return library
    if isinstance(library, str) and library == "default":
        return default_prior_library()
    if isinstance(library, (str, os.PathLike)):
        return load_library(library)
    raise TypeError(f"library must be a PriorLibrary, a path or 'default', got {type(library).__name__}")


def learn_prior(name: str, clip: Clip, *, solver: str | None = None, scale: dict | None = None,
                learn_from: Clip | None = None, library=None, dynamics: str = "random-walk"):
    """The prior ``name`` with variances learned from ``learn_from`` (default: the clip itself).

    With ``library`` (a :class:`~artrack.priors.library.pooled.PriorLibrary`, a path, or ``"default"`` for
    the bundled one) the prior comes from the library instead, for the clip's model and frame time, with
    ``dynamics`` "random-walk" or "constant-velocity". Learning from a clip is always the random walk.
    """
    from .. import priors

    if library is not None:
        if learn_from is not None:
            raise ArgumentError("give either a library or a clip to learn from, not both")
        return resolve_library(library).make_prior(name, clip.model, solver=solver, scale=scale or None,
                                                   dynamics=dynamics, frame_time=clip.frame_time)
    if dynamics != "random-walk":
        raise ArgumentError(f"dynamics {dynamics!r} needs a prior library (learning from a clip gives the "
                            f"paper's random walk)")
    src = clip if learn_from is None else learn_from
    if name not in PRIOR_NAMES:
        raise ArgumentError(f"prior must be one of {', '.join(PRIOR_NAMES)}, got {name!r}")
    scale = dict(scale or {})
    if name == "angular":
        if src.model.dof_names != clip.model.dof_names:
            raise ArgumentError("the clip to learn from has a different model")
        return priors.AngularPrior.from_angles(clip.model, src.theta, scales=scale or None)
    if src.model.end_effector_names != clip.model.end_effector_names:
        raise ArgumentError("the clip to learn from has different end-effectors")
    cls = priors.PRIORS[name]
    kwargs = {"solver": solver} if (name in ("projected", "brownian") and solver) else {}
    return cls.from_positions(clip.model, src.truth, scales=scale or None, **kwargs)


def user_config(**overrides) -> TrackConfig:
    """The settings ``artrack track`` runs with (not the paper's): :data:`USER_LAYERS` annealed layers and
    the body-part recovery (:data:`USER_RECOVERY`); keywords override any field of :class:`TrackConfig`.

    Measured on simulated strangers (issue 10's five cases × seeds 0-2, E after 15 frames, priors learned
    without the clip, the head's skin measured: :attr:`TrackConfig.head`): every one of the 15 runs at or
    under 6 cm (3.0-5.5), against 11 of 15 with the bundled mixture, one layer and no recovery (raising both
    hands: 10.7-11.8 cm)."""
    kw = {"layers": USER_LAYERS, "recovery": USER_RECOVERY, **overrides}
    return TrackConfig(**kw)


def make_likelihood(clip: Clip, sigma: float = TrackConfig.sigma, tau: float = TrackConfig.tau,
                    head_extension: float = 0.0, depth_noise: float = 0.0):
    """The filter's likelihood for ``clip``: half-cylinders facing its camera, tempered σ and τ (metres),
    the head's extension (m) and the depth noise κ (1/m) along the rays (0: the paper's distance)."""
    from ..observation.likelihood import HalfCylinderLikelihood

    return HalfCylinderLikelihood(clip.model, clip.camera_centre, sigma=sigma, tau=tau,
                                  skin=getattr(clip, "skin", "half"), head_extension=head_extension,
                                  depth_noise=depth_noise)


def make_tracker(model: Skeleton, prior, likelihood, config: TrackConfig, rng: np.random.Generator, initial,
                 frame_time: float) -> Tracker:
    """The particle filter of ``config`` (particles, resampling, estimator, annealed layers and their
    partitions, the body-part recovery) for ``model``, started at the pose ``initial`` (D,); ``frame_time``
    (s) scales the recovery's search."""
    recovery = None
    if config.recovery:
        from ..filter.recovery import BodyPartRecovery

        recovery = BodyPartRecovery(model, likelihood, frame_time=frame_time)
    return Tracker(model, prior, likelihood, config.particles, rng, initial, resampling=config.resampling,
                   ess_threshold=config.ess_threshold, estimator=config.estimator, layers=config.layers,
                   anneal_alpha=config.anneal_alpha, anneal_shrink=config.anneal_shrink,
                   anneal_partitions=_partitions(model, config), recovery=recovery)


def run_tracking(clip: Clip, config: TrackConfig = TrackConfig(), seed=0, *, learn_from: Clip | None = None,
                 library=None, dynamics: str | None = None, progress=None, prior=None,
                 warm_up: bool = True) -> TrackResult:
    """Track ``clip`` with ``config``; ``seed`` (int or SeedSequence) drives the filter alone.

    The prior is learned from ``learn_from`` (default: the clip itself, the paper's protocol), or taken from
    ``library`` (see :func:`learn_prior`) with ``dynamics`` (default the random walk);
    ``metrics["prior_source"]`` says which. A :class:`~artrack.priors.library.regimes.RegimeLibrary` first
    chooses its regime from the clip's point clouds (never its ground truth) and with it the library and,
    unless ``dynamics`` is given, the dynamics; ``metrics["regime"]`` records the choice and the speed.
    ``warm_up`` first compiles (or loads) the Numba kernels on a three-frame
    slice (:mod:`artrack.tracking.warmup`), so that no reported speed
    includes the compiler; it changes no result.
    ``prior``: a prior made elsewhere (the fair protocol's, trained on other clips) used as it is.
    """
    if not isinstance(clip, Clip):
        raise TypeError("run_tracking takes a Clip from prepare_clip")
    regime = None
    if library is not None:
        from ..priors.library.regimes import RegimeLibrary

        library = resolve_library(library)
        if isinstance(library, RegimeLibrary):  # moving or standing: chosen from the clouds, not the truth
            regime = library.choose(clip.model, clip.points[:clip.n_frames], clip.frame_time)
            if regime is None:  # the mixture: every particle carries its regime; it needs the velocity
                dynamics = dynamics or "constant-velocity"
            else:
                regime["source"] = f"{library.source}: {regime['regime']}"
                library, dynamics = library.select(regime["regime"], dynamics)
    dynamics = "random-walk" if dynamics is None else dynamics
    if warm_up:
        from .warmup import warm_up as _warm
        _warm(clip, config, learn_from, track=run_tracking, library=library, dynamics=dynamics, prior=prior)
    seq = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    rng = np.random.default_rng(seq)
    if prior is not None:
        prior_source = "given"
    else:
        prior = learn_prior(config.prior, clip, solver=config.solver, scale=config.scale, learn_from=learn_from,
                            library=library, dynamics=dynamics)
        if library is not None:
            prior_source = library.source if regime is None else regime["source"]
        else:
            src = clip if learn_from is None else learn_from
            prior_source = "clip:" + (src.source or src.name)
    head = head_extension(clip, config, library)
    kappa = ray_noise(clip, config, library)
    data_likelihood = make_likelihood(clip, config.sigma, config.tau, head, kappa)
    initial = clip.model.clip(clip.theta[0])
    trunk = trunk_prior(config, library, learn_from, clip, start=initial)
    likelihood = weigh_trunk(data_likelihood, trunk, clip.model)
    tracker = make_tracker(clip.model, prior, likelihood, config, rng, initial, clip.frame_time)
    T = clip.n_frames
    if config.start_velocity and tracker.state is not None and len(clip.points) > 1:
        from ..priors.state.start import start_velocity  # the subject's speed from the first two clouds

        tracker.state = start_velocity(prior, tracker.state, clip.points[0], clip.points[1])
    wall = time.perf_counter()
    estimates = tracker.run(clip.points[1:T], None if progress is None else (lambda i: progress(i + 1)))
    wall = time.perf_counter() - wall
    theta = np.array([initial] + [e.theta for e in estimates])
    pos = np.array([forward_kinematics(clip.model, initial)] + [e.positions for e in estimates])
    ee = clip.model.end_effectors
    tracked = pos[1:, ee]
    if clip.truth is not None:
        m = evaluate(tracked, clip.truth[1:], names=clip.model.end_effector_names, groups=LIMB_GROUPS)
    else:  # recorded points without ground truth: only the estimate's own smoothness
        m = {"error_m": None, "smoothness_m": smoothness(tracked), "truth_smoothness_m": None,
             "error_per_frame_m": None, "per_limb": {}}
    stage = {k: np.array([e.timings[k] for e in estimates]) for k in estimates[0].timings}
    ess = np.array([e.ess for e in estimates])
    spf = wall / (T - 1)
    fit = fit_measure(clip, pos[1:], clip.points[1:T], head)
    metrics = {
        "clip": clip.name, "prior": config.prior, "particles": config.particles, "frames": T,
        "tracked_frames": T - 1, "seed": None if not isinstance(seed, (int, np.integer)) else int(seed),
        "error_m": m["error_m"], "smoothness_m": m["smoothness_m"],
        "truth_smoothness_m": m["truth_smoothness_m"],
        "max_frame_error_m": None if m["error_per_frame_m"] is None else float(m["error_per_frame_m"].max()),
        "seconds_per_frame": spf, "fps": 1.0 / spf if spf > 0 else float("inf"),
        "stage_ms": {k: 1e3 * float(v.mean()) for k, v in stage.items()},
        "mean_ess": float(ess.mean()),
        "degenerate_frames": int(sum(e.degenerate for e in estimates)),
        "skin": getattr(clip, "skin", "half"), **fit["metrics"],
        "fit_residual_m": clip.fit_residual_m,
        "per_limb": {k: {"error_m": v["error_m"], "smoothness_m": v["smoothness_m"]}
                     for k, v in m["per_limb"].items()},
        "config": asdict(config),
        "prior_source": prior_source, "dynamics": dynamics, "head_extension_m": head,
        "depth_noise_per_m": kappa,
        "trunk_prior": trunk.describe() if likelihood is not data_likelihood else None,
    }
    if regime is not None:
        metrics["regime"] = regime
    if tracker.recovery is not None:  # how often the part-by-part search beat the best particle
        metrics["recovered_frames"] = int(tracker.recovered)
    if clip.placement is not None:
        metrics["camera_placement"] = clip.placement
    if clip.visible is not None:
        out = np.flatnonzero(clip.visible[:T] < 1.0)
        metrics["out_of_view_frames"] = out.tolist()
        if len(out):
            warnings.warn(f"{clip.name}: the subject is partly outside the camera's view in {len(out)} of {T} "
                          f"frames (first: frame {int(out[0])}); see metrics['out_of_view_frames']",
                          OutOfViewWarning, stacklevel=2)
    return TrackResult(config=config, clip_name=clip.name, seed=metrics["seed"], metrics=metrics, theta=theta,
                       positions=pos, truth=clip.truth, ess=ess,
                       log_likelihood=np.array([e.log_likelihood for e in estimates]), stage_seconds=stage,
                       error_per_frame=m["error_per_frame_m"],
                       per_limb_error_per_frame={k: v["error_per_frame_m"] for k, v in m["per_limb"].items()},
                       fit_share=fit["share"], fit_distance=fit["distance"], lost=fit["lost"])


def _partitions(model: Skeleton, config: TrackConfig):
    if not config.anneal_partitioned:
        return None
    from ..filter.annealed import body_partitions

    return body_partitions(model)
