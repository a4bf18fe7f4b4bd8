"""What a sweep runs: the grid, every setting that changes a result, and each run's seed.

See :mod:`artrack.experiments.sweep` for the reproducibility contract the seeds keep.
"""

from __future__ import annotations

import functools
import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import SweepError, short
from ..._version import __version__
from ...tracking.config import PAPER_PRIORS, PRIOR_NAMES, TrackConfig


CSV_COLUMNS = ("clip", "prior", "particles", "trial", "seed", "error_m", "smoothness_m", "seconds_per_frame",
               "mean_ess")
GROUND_TRUTHS = ("recorded", "pf")
PROTOCOLS = ("paper", "fair")
PAPER_PARTICLES = (25, 50, 100, 250, 500, 1000, 1500)
#: the tracker a sweep runs: "paper" (the paper's filter, :meth:`TrackConfig.paper`) or "default"
#: (``artrack track``'s, :meth:`TrackConfig.default`, with a held-out regime library)
PIPELINES = ("paper", "default")
#: the parts of the default pipeline an ablation switches off, one at a time (:meth:`SweepSpec.track_config`)
ABLATIONS = ("recovery", "layers", "trunk", "regimes", "head", "velocity")
FINGERPRINT_VERSION = 1

def _file_sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def clip_name(path: str | None) -> str:
    """The name a clip has in a sweep: the file's stem, or ``"default"`` for the built-in motion."""
    return "default" if path is None else Path(path).stem


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep runs: the grid and every setting that changes a result.

    ``clips`` are BVH paths (``None`` is the built-in motion); ``frames``
    ``None`` means whole clips. The filter options mirror
    :class:`artrack.tracking.run.TrackConfig`.
    """

    clips: tuple = (None,)
    priors: tuple = PAPER_PRIORS
    particles: tuple = PAPER_PARTICLES
    trials: int = 5
    frames: int | None = None
    points: int = 1000
    seed: int = 0
    sensor_seed: int = 0
    ground_truth: str = "recorded"
    gt_particles: int = 10000
    solver: str | None = None
    resampling: str = "systematic"
    ess_threshold: float = 1.0
    estimator: str = "angles"
    # the protocol (see artrack.experiments.fair): "paper" learns each prior on the scored clip,
    # "fair" a calibrated prior library on ``train`` (or, without it, the sweep's other clips)
    protocol: str = "paper"
    train: tuple = ()
    # sensitivity: extra runs with every std × each factor, at ``sensitivity_particles``
    # (default: the grid's smallest and largest count)
    std_factors: tuple = ()
    sensitivity_particles: tuple = ()
    # regimes (artrack.simulation.perturbations)
    frame_step: int = 1
    depth_noise: float = 1.0
    occlusion: tuple | None = None
    # the tracker (PIPELINES) and one part of the default pipeline switched off (ABLATIONS, or None)
    pipeline: str = "paper"
    ablate: str | None = None

    def __post_init__(self):
        clips = tuple(None if c is None else str(Path(c).expanduser().resolve()) for c in self.clips)
        if not clips:
            raise SweepError("a sweep needs at least one clip")
        names = [clip_name(c) for c in clips]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise SweepError(f"clip names must be unique in a sweep (file stems); repeated: {', '.join(dup)}")
        for c in clips:
            if c is not None and not os.path.isfile(c):
                raise SweepError(f"clip file not found: {c}")
        priors = tuple(self.priors)
        bad = [p for p in priors if p not in PRIOR_NAMES]
        if bad or not priors:
            raise SweepError(f"priors must be among {', '.join(PRIOR_NAMES)}, got {', '.join(bad) or 'none'}")
        priors = tuple(p for p in PRIOR_NAMES if p in priors)   # canonical order, no repeats
        try:
            particles = tuple(sorted({int(n) for n in self.particles}))
        except (TypeError, ValueError):
            raise SweepError(f"particle counts must be integers, got {short(self.particles)}") from None
        if not particles or any(n < 1 for n in particles) or any(int(n) != n for n in self.particles):
            raise SweepError(f"particle counts must be positive integers, got {short(self.particles)}")
        if int(self.trials) != self.trials or self.trials < 1:
            raise SweepError(f"trials must be a positive integer, got {short(self.trials)}")
        if self.frames is not None and (int(self.frames) != self.frames or self.frames < 2):
            raise SweepError(f"frames must be at least 2 (one given, one tracked), got {short(self.frames)}")
        if int(self.points) != self.points or self.points < 1:
            raise SweepError(f"points must be a positive integer, got {short(self.points)}")
        for name in ("seed", "sensor_seed"):
            v = getattr(self, name)
            if int(v) != v or v < 0:
                raise SweepError(f"{name} must be a non-negative integer, got {short(v)}")
        if self.ground_truth not in GROUND_TRUTHS:
            raise SweepError(f"ground truth must be one of {', '.join(GROUND_TRUTHS)}, got {short(self.ground_truth)}")
        if int(self.gt_particles) != self.gt_particles or self.gt_particles < 1:
            raise SweepError(f"gt_particles must be a positive integer, got {short(self.gt_particles)}")
        if self.protocol not in PROTOCOLS:
            raise SweepError(f"protocol must be one of {', '.join(PROTOCOLS)}, got {short(self.protocol)}")
        train = tuple(str(Path(c).expanduser().resolve()) for c in self.train)
        for c in train:
            if not os.path.isfile(c):
                raise SweepError(f"training clip file not found: {c}")
        if train and self.protocol != "fair":
            raise SweepError("--train is for the fair protocol (--protocol fair)")
        try:
            factors = tuple(sorted({float(f) for f in self.std_factors}))
            sens = tuple(sorted({int(n) for n in self.sensitivity_particles}))
        except (TypeError, ValueError):
            raise SweepError("std factors must be numbers and sensitivity particle counts integers") from None
        if any(not (np.isfinite(f) and f > 0) for f in factors):
            raise SweepError(f"std factors must be positive, got {short(self.std_factors)}")
        if factors and not sens:
            sens = (particles[0], particles[-1]) if len(particles) > 1 else particles
        if any(n < 1 for n in sens):
            raise SweepError(f"sensitivity particle counts must be positive, got {short(self.sensitivity_particles)}")
        if int(self.frame_step) != self.frame_step or self.frame_step < 1:
            raise SweepError(f"frame step must be a positive integer, got {short(self.frame_step)}")
        if not (np.isfinite(self.depth_noise) and self.depth_noise >= 0):
            raise SweepError(f"depth noise factor must be >= 0, got {short(self.depth_noise)}")
        if self.pipeline not in PIPELINES:
            raise SweepError(f"pipeline must be one of {', '.join(PIPELINES)}, got {short(self.pipeline)}")
        if self.ablate is not None and self.ablate not in ABLATIONS:
            raise SweepError(f"ablate must be one of {', '.join(ABLATIONS)}, got {short(self.ablate)}")
        if self.ablate is not None and self.pipeline != "default":
            raise SweepError("an ablation switches off a part of the default pipeline (pipeline='default')")
        if self.pipeline == "default" and self.protocol != "fair":
            raise SweepError("the default pipeline is compared with the fair protocol only (its prior library "
                             "is trained without the scored clip): give protocol='fair'")
        if self.pipeline == "default" and factors:
            raise SweepError("std factors (sensitivity runs) are for the paper pipeline's priors")
        from ...simulation.perturbations import parse_occlusion

        object.__setattr__(self, "occlusion", parse_occlusion(self.occlusion))
        object.__setattr__(self, "train", train)
        object.__setattr__(self, "std_factors", factors if factors else ())
        object.__setattr__(self, "sensitivity_particles", sens if factors else ())
        object.__setattr__(self, "frame_step", int(self.frame_step))
        object.__setattr__(self, "depth_noise", float(self.depth_noise))
        object.__setattr__(self, "clips", clips)
        object.__setattr__(self, "priors", priors)
        object.__setattr__(self, "particles", particles)
        object.__setattr__(self, "trials", int(self.trials))
        object.__setattr__(self, "frames", None if self.frames is None else int(self.frames))
        # the filter options are checked here (by TrackConfig), not in the middle of the sweep
        self.track_config(priors[0], particles[0])
        from ...tracking.resources import MAX_PARTICLES, MAX_POINTS, check_count  # the hard size limits (issue 15)

        check_count(particles[-1], "particles", MAX_PARTICLES)
        check_count(self.gt_particles, "gt_particles", MAX_PARTICLES)
        check_count(self.points, "points", MAX_POINTS)

    @property
    def clip_names(self) -> tuple:
        return tuple(clip_name(c) for c in self.clips)

    @property
    def run_solver(self) -> str | None:
        """The projection solver the runs use: ``solver`` when given; else, under the paper protocol,
        the exact ``"lm"``, whose iterates the protocol's recorded rows reproduce bit for bit on one CPU (its
        reproducibility guarantee), and under the fair protocol the priors' default (``"lm-fast"``)."""
        if self.solver is not None:
            return self.solver
        return "lm" if self.protocol == "paper" else None

    def track_config(self, prior: str, particles: int) -> TrackConfig:
        """The settings of a run: the paper's filter, or the default pipeline with :attr:`ablate`'s part off.

        The ablations: "recovery" (no body-part recovery), "layers" (one layer), "trunk" (no trunk prior),
        "head" (the joint's head, not measured), "velocity" (the random walk wherever the default pipeline
        would use the constant velocity); "regimes" changes the prior source, not the settings (the pooled
        library's single prior instead of the regime library's: :func:`artrack.experiments.fair.library_kind`).
        """
        common = dict(prior=prior, particles=int(particles), resampling=self.resampling,
                      ess_threshold=self.ess_threshold, estimator=self.estimator)
        if self.pipeline == "paper":
            return TrackConfig.paper(solver=self.run_solver, **common)
        off = {"recovery": {"recovery": False}, "layers": {"layers": 1}, "trunk": {"trunk": "off"},
               "head": {"head": "joint"}, "velocity": {"dynamics": "random-walk"}}.get(self.ablate, {})
        return TrackConfig.default(solver=self.solver or TrackConfig.solver, **common, **off)

    def clip_options(self) -> dict:
        """The keywords of :func:`artrack.tracking.run.prepare_clip` this sweep films its clips with."""
        return {"points": self.points, "sensor_seed": self.sensor_seed, "frame_step": self.frame_step,
                "depth_noise": self.depth_noise, "occlusion": self.occlusion}

    def gt_config(self) -> TrackConfig:
        """The pseudo-ground-truth filter's settings: the paper's filter, whatever the pipeline."""
        return TrackConfig.paper(prior="projected", particles=int(self.gt_particles), solver=self.run_solver,
                                 resampling=self.resampling, ess_threshold=self.ess_threshold,
                                 estimator=self.estimator)

    def fingerprint(self) -> dict:
        """Every setting a result depends on, except the grid (which may grow between reruns)."""
        clips = {clip_name(c): ("builtin" if c is None else _file_sha256(c)) for c in self.clips}
        return {
            "version": FINGERPRINT_VERSION, "clips": clips, "frames": self.frames, "points": self.points,
            "seed": self.seed, "sensor_seed": self.sensor_seed, "ground_truth": self.ground_truth,
            "gt_particles": self.gt_particles if self.ground_truth == "pf" else None,
            "solver": self.solver, "resampling": self.resampling, "ess_threshold": float(self.ess_threshold),
            "estimator": self.estimator,
            # the code's own defaults that shape every run: a folder made by another
            # version, or with other likelihood settings, is not silently reused
            "artrack": __version__, "likelihood_sigma": TrackConfig.sigma, "likelihood_tau": TrackConfig.tau,
            # ... nor one made by edited code that kept the version number
            "code": code_fingerprint(),
        } | self._protocol_fingerprint()

    def _protocol_fingerprint(self) -> dict:
        """The protocol, its training set and the regime — only where they differ from the paper's
        defaults, so a paper-protocol folder's fingerprint keeps its old keys."""
        out = {}
        if self.protocol != "paper":
            out["protocol"] = self.protocol
            out["train"] = {clip_name(c): _file_sha256(c) for c in self.train}
            if len(self.clips) < 2 and not self.train:
                # one clip, no --train: the bundled library (its file's hash)
                from ...priors.library.pooled import DEFAULT_LIBRARY_PATH
                out["library"] = _file_sha256(str(DEFAULT_LIBRARY_PATH))
                if self.pipeline == "default":
                    from ...priors.library.regimes import DEFAULT_REGIMES_PATH

                    out["regimes_library"] = _file_sha256(str(DEFAULT_REGIMES_PATH))
        if self.frame_step != 1:
            out["frame_step"] = self.frame_step
        if self.depth_noise != 1.0:
            out["depth_noise"] = self.depth_noise
        if self.occlusion is not None:
            out["occlusion"] = list(self.occlusion)
        if self.pipeline != "paper":
            out["pipeline"] = self.pipeline
        if self.ablate is not None:
            out["ablate"] = self.ablate
        return out


#: parts of the package that cannot change a run's numbers: the command line,
#: benchmarks, figures and renderings (edits there leave a sweep folder valid)
_PRESENTATION = ("cli/", "viz/", "bench/", "io/rundir.py")


def package_root() -> Path:
    """The folder of the installed ``artrack`` package."""
    return Path(__file__).resolve().parents[2]


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """A hash (16 hex digits) of the package's source that shapes a run's results.

    Every ``.py`` file of the installed ``artrack`` package except the
    presentation layer (:data:`_PRESENTATION`), by relative path and content.
    """
    root = package_root()
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if any(rel.startswith(p) for p in _PRESENTATION):
            continue
        h.update(rel.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


@dataclass(frozen=True, order=True)
class RunKey:
    """One run of a sweep."""

    clip: str
    prior: str
    particles: int
    trial: int
    # 0: the protocol's own run; > 0: a sensitivity run with every std × factor
    factor: float = 0.0

    @property
    def filename(self) -> str:
        tail = f"__x{self.factor:g}" if self.factor else ""
        return f"{self.clip}__{self.prior}__{self.particles}__{self.trial}{tail}.json"

    @property
    def label(self) -> str:
        tail = f" std ×{self.factor:g}" if self.factor else ""
        return f"{self.clip} {self.prior} N={self.particles} trial {self.trial}{tail}"


def _clip_index(name: str) -> int:
    # a fixed 32-bit hash of the name: the clip's place among the root's children
    return int.from_bytes(hashlib.sha256(name.encode("utf-8")).digest()[:4], "big")


def _seed_int(seq: np.random.SeedSequence) -> int:
    hi, lo = (int(x) for x in seq.generate_state(2, np.uint32))
    return ((hi << 32) | lo) & (2 ** 63 - 1)


def run_seed(root_seed: int, key: RunKey) -> int:
    """The integer seed of ``key``'s run: a function of the key and the root seed alone.

    A sensitivity run has the seed of the protocol's own run of its clip, prior, count and trial
    (common random numbers: the curve against the factor shows the factor, not the noise)."""
    seq = np.random.SeedSequence(int(root_seed), spawn_key=(0, _clip_index(key.clip),
                                                            PRIOR_NAMES.index(key.prior), int(key.particles),
                                                            int(key.trial)))
    return _seed_int(seq)


def gt_seed(root_seed: int, clip: str, particles: int) -> int:
    """The seed of the pseudo-ground-truth filter of ``clip`` (its own branch of the root)."""
    return _seed_int(np.random.SeedSequence(int(root_seed), spawn_key=(1, _clip_index(clip), int(particles))))


def tasks(spec: SweepSpec) -> list[RunKey]:
    """Every run of the grid, in the canonical order (clips as given, priors, particles, trials)."""
    main = [RunKey(c, p, n, t) for c in spec.clip_names for p in spec.priors for n in spec.particles
            for t in range(spec.trials)]
    return main + sensitivity_tasks(spec)


def sensitivity_tasks(spec: SweepSpec) -> list[RunKey]:
    """The sensitivity runs: every clip, prior, sensitivity count, trial and std factor."""
    return [RunKey(c, p, n, t, f) for c in spec.clip_names for p in spec.priors
            for n in spec.sensitivity_particles for f in spec.std_factors for t in range(spec.trials)]


def _sort_key(spec: SweepSpec):
    order = {c: i for i, c in enumerate(spec.clip_names)}
    return lambda r: (order.get(r["clip"], len(order)), r["clip"], PRIOR_NAMES.index(r["prior"]),
                      float(r.get("factor", 0.0)), int(r["particles"]), int(r["trial"]))
