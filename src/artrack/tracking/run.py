"""One tracking run: a prepared clip, a configuration and a seed -> the filter's track and its metrics.

:func:`run_tracking` builds the likelihood (half-cylinders facing the clip's
camera, or the full skin for fused clouds; the head's extension, the rays and
the trunk prior as :class:`~.config.TrackConfig` says), the prior (from
:func:`~.prior_source.resolve_prior_source`'s source) and the particle filter,
starts it at the clip's first pose, tracks every following frame and measures
E and S (Eqs. 10-11) against the recorded end-effector positions over the
tracked frames (the first frame, which is given, is excluded).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import asdict, dataclass

import numpy as np

from ..core.humans import LIMB_GROUPS
from ..core.kinematics import forward_kinematics
from ..core.skeleton import Skeleton
from ..filter import Tracker
from ..metrics import evaluate, smoothness
from .clip import Clip, OutOfViewWarning
from .config import LAYER_POINTS, TrackConfig
from .fit_measure import fit_measure
from .frames import coordinates
from .likelihood_settings import head_extension, kernel_precision, ray_noise, trunk_prior, weigh_trunk
from .prior_source import learn_prior, resolve_library, resolve_prior_source

__all__ = ["TrackResult", "run_tracking", "make_tracker", "make_likelihood"]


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


def make_likelihood(clip: Clip, sigma: float = TrackConfig.sigma, tau: float = TrackConfig.tau,
                    head_extension: float = 0.0, depth_noise: float = 0.0, precision: str = "double"):
    """The filter's likelihood for ``clip``: half-cylinders facing its camera, tempered σ and τ (metres),
    the head's extension (m), the depth noise κ (1/m) along the rays (0: the paper's distance) and the
    kernel's ``precision`` ("double" or "single": :func:`~.likelihood_settings.kernel_precision`)."""
    from ..observation.likelihood import HalfCylinderLikelihood

    return HalfCylinderLikelihood(clip.model, clip.camera_centre, sigma=sigma, tau=tau,
                                  skin=getattr(clip, "skin", "half"), head_extension=head_extension,
                                  depth_noise=depth_noise, precision=precision)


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
                   anneal_partitions=_partitions(model, config), recovery=recovery,
                   anneal_points=LAYER_POINTS)


def run_tracking(clip: Clip, config: TrackConfig = TrackConfig(), seed=0, *, learn_from: Clip | None = None,
                 library=None, dynamics: str | None = None, progress=None, prior=None,
                 warm_up: bool = True, initial_other=None) -> TrackResult:
    """Track ``clip`` with ``config``; ``seed`` (int or SeedSequence) drives the filter alone.

    The prior's source is ``config``'s (:func:`~.prior_source.resolve_prior_source`: ``config.library``,
    ``config.dynamics``, ``config.per_limb``), unless ``learn_from`` (a clip to learn the variances from) or
    ``library`` (a library object or path, with ``dynamics``, default the random walk) is given;
    ``metrics["prior_source"]`` says which. A :class:`~artrack.priors.library.regimes.RegimeLibrary` first
    chooses its regime from the clip's point clouds (never its ground truth) and with it the library and,
    unless ``dynamics`` is given, the dynamics; ``metrics["regime"]`` records the choice and the speed.
    ``warm_up`` first compiles (or loads) the Numba kernels on a three-frame
    slice (:mod:`artrack.tracking.warmup`), so that no reported speed
    includes the compiler; it changes no result.
    ``initial_other``: a second start pose (D,), the front/back sense the start could not rule out
    (:attr:`artrack.initialisation.start.Initialisation.theta0_other`): half the particles start there.
    ``prior``: a prior made elsewhere (the fair protocol's, trained on other clips) used as it is.
    """
    if not isinstance(clip, Clip):
        raise TypeError("run_tracking takes a Clip from prepare_clip")
    regime = None
    if prior is None and learn_from is None and library is None:
        learn_from, library, dynamics = resolve_prior_source(config, dynamics=dynamics)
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
    data_likelihood = make_likelihood(clip, config.sigma, config.tau, head, kappa, kernel_precision(config, library))
    initial = clip.model.clip(clip.theta[0])
    trunk = trunk_prior(config, library, learn_from, clip, start=initial)
    likelihood = weigh_trunk(data_likelihood, trunk, clip.model)
    tracker = make_tracker(clip.model, prior, likelihood, config, rng, initial, clip.frame_time)
    if initial_other is not None:  # the start kept both front/back senses: half the particles start at the other
        from ..initialisation.facing import keep_both_senses

        keep_both_senses(tracker, initial_other)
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
        "depth_noise_per_m": kappa, "kernel_precision": data_likelihood.precision,
        "trunk_prior": trunk.describe() if likelihood is not data_likelihood else None,
        # the clip's frame is the tracker's: the identity (clouds turned by a start say otherwise: .frames)
        "coordinates": coordinates(config.frame),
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
