"""The settings of a tracking run, and its two presets: :meth:`TrackConfig.default` and :meth:`TrackConfig.paper`.

Everything that shapes a run but the data and the seed: the prior and where its
variances come from, the particle filter (particles, resampling, annealed layers,
recovery) and the likelihood (σ, τ, the skin's head, the rays, the trunk prior).
``TrackConfig()`` is ``artrack track``'s configuration, so the Python API and
the command line start from the same defaults.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import ArgumentError, short
from ..filter import check_options
from ..filter.annealed import ALPHA, SHRINK

__all__ = ["TrackConfig", "PRIOR_NAMES", "PAPER_PRIORS", "DEFAULT_PARTICLES", "USER_LAYERS", "USER_RECOVERY",
           "LAYER_POINTS", "HEADS", "RAYS", "PRECISIONS", "TRUNKS", "STANCES", "LIBRARY_CHOICES", "DYNAMICS_CHOICES", "user_config"]

#: every prior a run can use; a sweep's seeds use the index here, so new priors go at the END
#: (the seeds of every existing run stay as they were)
PRIOR_NAMES = ("angular", "projected", "tangent", "brownian")
#: the paper's three priors (its claims compare these; a sweep runs them by default)
PAPER_PRIORS = PRIOR_NAMES[:3]
DEFAULT_PARTICLES = 500
#: annealed layers of :meth:`TrackConfig.default` (``artrack track``), for a BVH clip and recorded clouds alike;
#: the paper's filter has 1 (docs/priors-library.md has the measurements behind the choice)
USER_LAYERS = 3
#: whether :meth:`TrackConfig.default` searches the best particle again part by part every frame
#: (:class:`artrack.filter.recovery.BodyPartRecovery`); the paper's filter does not
USER_RECOVERY = True
#: the most points of a frame each intermediate annealed layer of a run weighs (evenly spread, scaled to the
#: whole cloud's sum: :class:`artrack.filter.annealed.AnnealSettings`; the final weights weigh every point);
#: None: every point (docs/benchmarks.md, "Layers and recovery on a share of the points")
LAYER_POINTS = None
#: TrackConfig.library: "default" (the bundled prior source), "clip" (learned from the tracked recording: the
#: paper's protocol) or a prior-library file
LIBRARY_CHOICES = ("default", "clip")
#: TrackConfig.dynamics: None (the prior source's own choice) or one of these
DYNAMICS_CHOICES = ("random-walk", "constant-velocity")



#: TrackConfig.head: the skin's head ("joint": the paper's; "measured": from the first cloud; "auto")
HEADS = ("auto", "joint", "measured")
#: TrackConfig.rays: the likelihood's depth noise along each point's ray ("off": the paper's distance;
#: "camera": the clip's camera model's; "auto")
RAYS = ("auto", "camera", "off")
#: TrackConfig.trunk: the static prior on the torso's angles against the pelvis (and the hips' abduction and
#: twist) in the filter's weights
#: ("off": the paper's weights; "on": the library's or the learned-from clip's; "auto")
TRUNKS = ("auto", "on", "off")
#: TrackConfig.precision: the likelihood kernel's arithmetic ("double": float64, the paper's protocol;
#: "single": float32 distances, float64 sums; "auto": single with a library prior, double when learned from the
#: clip)
PRECISIONS = ("auto", "single", "double")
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
    collapse onto one particle and the filter degenerates into a greedy search;
    a wide τ lets a limb the filter drifted from still pull the particles back
    (docs/paper-reproduction.md has the measurements).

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

    ``precision``: the likelihood kernel's arithmetic: "double" (float64, the paper's protocol), "single"
    (the distances in float32 with float64 sums: about twice as fast, each log-likelihood within about 1e-5 nats
    of the double one; :mod:`artrack.observation._likelihood_numba`) or "auto" (single when the prior comes
    from a library, double when it is learned from the clip: the paper's protocol unchanged).

    ``trunk``: whether the filter weighs particles by the likelihood times a static Gaussian on the torso's
    angles against the pelvis and the hips' abduction and twist, learned from the recordings
    (:mod:`artrack.priors.trunk`: the cloud cannot tell a tilted pelvis under a bent torso from an
    upright one, nor see a thigh's twist): "off" (the paper's weights), "on"
    (the library's, or fitted to the clip the variances are learned from) or "auto" (the library's when the
    prior comes from a library that has one, off when it is learned from the clip).

    ``library``: where the prior's variances come from: "default" (the bundled two regimes of motion,
    :func:`artrack.priors.library.files.default_prior_library`), "clip" (learned from the tracked recording
    itself: the paper's protocol) or the path of a prior library (``artrack learn``). ``dynamics``: None
    (the source's own: each regime's, the library's constant velocity, the clip's random walk) or
    "random-walk" / "constant-velocity" (library priors only). ``per_limb``: None (the source as it is),
    True (a pooled library with per-particle, per-limb spread) or False (the pooled library as it is).
    :func:`artrack.tracking.prior_source.resolve_prior_source` turns the three into the run's prior source.

    ``stance``: where that prior's means of the hips' abduction and twist come from: "library" (the
    recordings' pooled means, the default) or "start" (the start pose's, the subject's own stance: a
    walker's legs swing nearer each other than a kicker's stand; :func:`artrack.priors.trunk.at_stance`).
    The spine's means and every spread are the recordings' either way.

    ``frame``: where the outputs of clouds tracked from a start found in them are: "input" (the clouds' own
    frame, the default) or "canonical" (the tracker's +Y-up frame); either way the run records the transform
    between the two (:mod:`artrack.tracking.frames`).

    Two presets: :meth:`default` (what ``artrack track`` runs, and what ``TrackConfig()`` gives: 3 annealed
    layers, the body-part recovery, the bundled prior source) and :meth:`paper` (the paper's filter: one
    layer, no recovery, the variances learned from the tracked clip; the sweep's paper protocol).
    """

    # the angular prior: inside the default pipeline neither spatial prior tracks with a detectably lower
    # error in any regime of the study (docs/study-priors.md), and the angular prior is the cheapest to draw
    prior: str = "angular"
    particles: int = DEFAULT_PARTICLES
    solver: str | None = "lm-fast"
    resampling: str = "systematic"
    ess_threshold: float = 1.0
    estimator: str = "angles"
    sigma: float = 0.10
    tau: float = 0.25
    scale: dict = field(default_factory=dict)
    layers: int = USER_LAYERS
    anneal_alpha: float = ALPHA
    anneal_shrink: float = SHRINK
    start_velocity: bool = True
    anneal_partitioned: bool = False
    recovery: bool = USER_RECOVERY
    head: str = "auto"
    rays: str = "auto"
    precision: str = "auto"
    trunk: str = "auto"
    stance: str = "library"
    library: str = "default"
    dynamics: str | None = None
    per_limb: bool | None = None
    frame: str = "input"

    def __post_init__(self):
        from .frames import check_frame

        check_frame(self.frame)
        if self.head not in HEADS:
            raise ArgumentError(f"head must be one of {', '.join(HEADS)}, got {short(self.head)}")
        if self.trunk not in TRUNKS:
            raise ArgumentError(f"trunk must be one of {', '.join(TRUNKS)}, got {short(self.trunk)}")
        if self.stance not in STANCES:
            raise ArgumentError(f"stance must be one of {', '.join(STANCES)}, got {short(self.stance)}")
        if self.rays not in RAYS:
            raise ArgumentError(f"rays must be one of {', '.join(RAYS)}, got {short(self.rays)}")
        if self.precision not in PRECISIONS:
            raise ArgumentError(f"precision must be one of {', '.join(PRECISIONS)}, got {short(self.precision)}")
        if not isinstance(self.library, str) or not self.library:
            raise ArgumentError(f"library must be 'default', 'clip' or a prior-library path, got {short(self.library)}")
        if self.dynamics is not None and self.dynamics not in DYNAMICS_CHOICES:
            raise ArgumentError(f"dynamics must be one of {', '.join(DYNAMICS_CHOICES)}, got {short(self.dynamics)}")
        if self.per_limb is not None and not isinstance(self.per_limb, bool):
            raise ArgumentError(f"per_limb must be true, false or unset, got {short(self.per_limb)}")
        if self.library == "clip" and (self.per_limb or self.dynamics not in (None, "random-walk")):
            raise ArgumentError("per_limb and constant-velocity dynamics need a prior library, not library='clip' "
                                "(learning from the clip gives the paper's random walk)")
        if self.prior not in PRIOR_NAMES:
            raise ArgumentError(f"prior must be one of {', '.join(PRIOR_NAMES)}, got {short(self.prior)}")
        from .resources import MAX_PARTICLES, check_count, check_sigma_tau  # physical ranges, in one place

        check_count(self.particles, "particles", MAX_PARTICLES)
        check_sigma_tau(self.sigma, self.tau)
        check_options(self.resampling, self.ess_threshold, self.estimator)
        from ..filter.annealed import AnnealSettings

        AnnealSettings(self.layers, self.anneal_alpha, self.anneal_shrink)
        if self.solver is not None:
            from ..manifold.projection import SOLVERS
            if self.solver not in SOLVERS:
                raise ArgumentError(f"solver must be one of {SOLVERS}, got {short(self.solver)}")
        from ..priors.learning import _check_factor

        for k, v in self.scale.items():
            _check_factor(k, v)

    @classmethod
    def default(cls, **overrides) -> TrackConfig:
        """What ``artrack track`` runs (the same as ``TrackConfig()``); keywords override any field."""
        return cls(**overrides)

    @classmethod
    def paper(cls, **overrides) -> TrackConfig:
        """The paper's filter: one layer, no body-part recovery, the variances learned from the tracked clip
        (its ``auto`` head, rays and trunk then keep the paper's skin, distance and weights); keywords
        override any field. The sweep's paper protocol runs exactly this."""
        return cls(**{"layers": 1, "recovery": False, "library": "clip", **overrides})

    @property
    def is_paper(self) -> bool:
        """Whether this is the paper's filter (one layer, no recovery, learned from the clip)."""
        return self.layers == 1 and not self.recovery and self.library == "clip"


def user_config(**overrides) -> TrackConfig:
    """:meth:`TrackConfig.default` (kept for callers of earlier versions); keywords override any field."""
    return TrackConfig.default(**overrides)
