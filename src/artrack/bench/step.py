"""Benchmark section ``step``: one full filter step, projected prior, N = 1500, K = 1000.

The clip ``wave-both-hands_normal_001.bvh`` (or the built-in motion without
the data folder) is prepared as ``artrack track`` does: tracking model, fitted
angles, variances learned from its ground truth, simulated camera with 1000
points a frame. A filter of 1500 particles is started at frame 0 and stepped
through the following frames; each step (predict + weigh + estimate +
resample) is timed and the median over the steps is reported, with each
stage's median. The first steps are run once beforehand so compilation is
not counted.

A second case, ``large_cloud``, is the real sensors' load: fused clouds of
16,000 points a frame (eight simulated cameras around the subject, 2,000 points
each, no camera centre: the full-cylinder skin), voxel-downsampled at input to
:data:`artrack.initialisation.person.DEFAULT_MAX_POINTS` and tracked as ``artrack track
--points`` does: the default prior and :data:`artrack.tracking.run.DEFAULT_PARTICLES`
particles, :data:`~artrack.tracking.run.USER_LAYERS` annealed layers and the
body-part recovery (:func:`artrack.tracking.run.user_config`); its time a
frame includes the downsampling. ``large_cloud_plain_ms`` is the same with the
paper's filter (one layer, no recovery, the double-precision kernel; the default pipeline's is
:func:`artrack.tracking.likelihood_settings.kernel_precision`'s for a library prior, as ``artrack track``'s).

A third case, ``user``, is ``artrack track CLIP.bvh``'s filter on the first clip: the default number of
particles, annealed layers, the body-part recovery and the likelihood's depth noise along the rays
(the camera's κ; ``user_no_rays_ms`` without it), with the default prior (``user_prior``), learned from the
clip as the reference's is. Its time a frame is the median over the steps.

Every time of the default pipeline is also given as a ratio to the paper's step measured in the same run
(``_x``: the machine's absolute times swing with its load, the ratios much less): a paper step is timed
right before each frame of the pipeline (:class:`Interleaved`), so that the two share the machine's load
of the moment, and the ratio is the median frame over the median of those paper steps
(``large_cloud_paper_ms``, ``user_paper_ms``): the whole frame
(``large_cloud_x``, ``user_x``), each stage of it (``large_cloud_stage_<stage>_x``, ``user_stage_<stage>_x``:
the prior's prediction, each annealed layer and its likelihood, the final weighing, the recovery, the
estimate, the resampling and, for the large cloud, the downsampling; :meth:`artrack.filter.Tracker._timings`),
and a curve of the large cloud's frame against the points kept (``curve_points_<K>_x``, the fused cloud
subsampled to K points, the default particles) and against the particles (``curve_particles_<N>_x``, the
cloud downsampled as above).
"""

from __future__ import annotations

import numpy as np

from .data import bench_clip_or_builtin

N_PARTICLES = 1500
N_POINTS = 1000
N_STEPS = 40


class Interleaved:
    """The paper's step, taken between the frames of the run it is the reference of.

    ``make()`` gives a fresh paper filter and ``points`` its frames (the first is its start); :meth:`step`
    takes the next step and returns its seconds, starting a fresh filter when the frames run out.
    :meth:`timed` runs ``frame()`` (returning its seconds, or a dict of stage seconds with ``"total"``)
    right after a paper step, ``n`` times: ``(frames, paper seconds)``.
    """

    def __init__(self, make, points):
        self.make, self.points = make, points
        self.tracker, self.t = make(), 1

    def step(self) -> float:
        if self.t >= len(self.points):
            self.tracker, self.t = self.make(), 1
        s = self.tracker.step(self.points[self.t]).timings["total"]
        self.t += 1
        return s

    def timed(self, frame, n: int):
        frames, paper = [], []
        for _ in range(n):
            paper.append(self.step())
            frames.append(frame())
        return frames, paper


def run() -> dict:
    from ..tracking.config import TrackConfig
    from ..tracking.prior_source import learn_prior
    from ..tracking.run import make_likelihood
    from ..tracking.clip import prepare_clip
    from ..filter import Tracker

    path, name = bench_clip_or_builtin()
    clip = prepare_clip(path, N_STEPS + 1, points=N_POINTS)
    config = TrackConfig.paper(prior="projected", particles=N_PARTICLES)
    prior = learn_prior("projected", clip)
    likelihood = make_likelihood(clip)

    def tracker():
        return Tracker(clip.model, prior, likelihood, N_PARTICLES, np.random.default_rng(0), clip.theta[0])

    warm = tracker()
    for t in range(1, 4):
        warm.step(clip.points[t])
    tr = tracker()
    records = [tr.step(clip.points[t]) for t in range(1, clip.n_frames)]
    total = np.array([r.timings["total"] for r in records])
    ms = 1e3 * float(np.median(total))
    out = {"clip": name, "ms": round(ms, 3), "fps": round(1e3 / ms, 1), "particles": N_PARTICLES,
           "points": N_POINTS, "steps_timed": len(records), "solver": getattr(prior, "solver", None),
           "prior": config.prior}
    for stage in ("predict", "weigh", "estimate", "resample"):
        out[f"{stage}_ms"] = round(1e3 * float(np.median([r.timings[stage] for r in records])), 3)
    out["mean_ess"] = round(float(np.mean([r.ess for r in records])), 1)
    paper = Interleaved(tracker, clip.points)
    out.update({f"large_cloud_{k}": v for k, v in _large_cloud(path, clip, paper).items()})
    # artrack track's step with its own prior (TrackConfig().prior, learned from the clip as the reference's)
    default = prior if TrackConfig().prior == "projected" else learn_prior(TrackConfig().prior, clip)
    out.update({f"user_{k}": v for k, v in _user(clip, default, paper).items()})
    out["user_prior"] = TrackConfig().prior
    return out


def _stage_ratios(records, paper_ms: float) -> dict:
    """``stage_<name>_x``: the median of each stage of ``records`` (dicts of seconds) over ``paper_ms``."""
    out = {}
    for k in records[0]:
        if k != "total":
            out[f"stage_{k}_x"] = round(1e3 * float(np.median([r[k] for r in records])) / paper_ms, 4)
    return out


def _user(clip, prior, paper: Interleaved) -> dict:
    """``artrack track``'s step: 3 layers, the recovery, the rays and the bundled library's trunk prior
    (``ms``); without the rays (``no_rays_ms``); without the trunk prior (``no_trunk_ms``)."""
    from ..tracking.config import DEFAULT_PARTICLES, user_config
    from ..tracking.run import make_likelihood, make_tracker
    from ..tracking.likelihood_settings import kernel_precision, weigh_trunk
    from ..priors.library.regimes import default_regimes

    config = user_config(particles=DEFAULT_PARTICLES)
    trunk = default_regimes().standing.trunk_prior
    out = {}
    for name, rays, weigh in (("ms", True, True), ("no_rays_ms", False, True), ("no_trunk_ms", True, False)):
        kappa = clip.camera.depth_noise if rays else 0.0
        lik = make_likelihood(clip, config.sigma, config.tau, 0.0, kappa, kernel_precision(config, "default"))
        if weigh:
            lik = weigh_trunk(lik, trunk, clip.model)

        def tracker():
            return make_tracker(clip.model, prior, lik, config, np.random.default_rng(0), clip.theta[0],
                                clip.frame_time)

        tracker().step(clip.points[1])  # warm-up: compiles the kernels
        tr = tracker()
        frames = iter(range(1, clip.n_frames))
        records, steps = paper.timed(lambda: tr.step(clip.points[next(frames)]).timings, clip.n_frames - 1)
        out[name] = round(1e3 * float(np.median([r["total"] for r in records])), 2)
        if name == "ms":
            paper_ms = 1e3 * float(np.median(steps))
            out["paper_ms"] = round(paper_ms, 3)
            out["x"] = round(out[name] / paper_ms, 3)
            out.update(_stage_ratios(records, paper_ms))
    out["depth_noise_per_m"] = clip.camera.depth_noise
    return {"particles": DEFAULT_PARTICLES, "layers": config.layers, "recovery": config.recovery,
            "trunk_prior": trunk is not None, **out}


LARGE_POINTS = 16000
LARGE_STEPS = 20
#: the curve's points kept a frame and particles, and the steps timed at each
CURVE_POINTS = (250, 500, 1000, 2000, 4000)
CURVE_PARTICLES = (100, 250, 500, 1000)
CURVE_STEPS = 4


def _large_cloud(path, clip, paper: Interleaved) -> dict:
    import time

    from ..tracking.config import DEFAULT_PARTICLES, TrackConfig, user_config
    from ..tracking.prior_source import learn_prior
    from ..tracking.run import make_tracker
    from ..experiments.strangers import simulate_stranger
    from ..observation.likelihood import HalfCylinderLikelihood
    from ..initialisation.person import DEFAULT_MAX_POINTS, voxel_downsample
    from ..tracking.likelihood_settings import kernel_precision

    s = simulate_stranger(path, frames=LARGE_STEPS + 1, points=LARGE_POINTS // 8, cameras=8)
    user = user_config(particles=DEFAULT_PARTICLES)
    # the paper's filter with the reference's prior; the default pipeline with its own (TrackConfig().prior)
    priors = {True: learn_prior("projected", clip), False: learn_prior(user.prior, clip)}
    # the kernel's arithmetic as each would run it: the paper's double, artrack track's (a library prior) its own
    liks = {plain: HalfCylinderLikelihood(clip.model, None, sigma=0.10, tau=0.25, skin="full",
                                          precision="double" if plain else kernel_precision(user, "default"))
            for plain in (True, False)}

    def tracker(plain, particles=DEFAULT_PARTICLES):
        config = TrackConfig.paper(prior="projected", particles=particles) if plain else \
            user_config(particles=particles)
        return make_tracker(clip.model, priors[plain], liks[plain], config, np.random.default_rng(0),
                            clip.theta[0], clip.frame_time)

    out = {}
    for plain in (False, True):
        tracker(plain).step(voxel_downsample(s["clouds"][1], DEFAULT_MAX_POINTS))  # warm-up
        tr = tracker(plain)
        kept = []
        frames = iter(s["clouds"][1:])

        def frame():
            P = next(frames)
            t0 = time.perf_counter()
            small = voxel_downsample(P, DEFAULT_MAX_POINTS)
            t1 = time.perf_counter()
            est = tr.step(small)
            kept.append(len(small))
            return {"downsample": t1 - t0, **est.timings, "total": time.perf_counter() - t0}

        records, steps = paper.timed(frame, len(s["clouds"]) - 1)
        paper_ms = 1e3 * float(np.median(steps))
        ms = round(1e3 * float(np.median([r["total"] for r in records])), 2)
        out["plain_ms" if plain else "ms"] = ms
        out["plain_x" if plain else "x"] = round(ms / paper_ms, 3)
        if not plain:
            out["paper_ms"] = round(paper_ms, 3)
            stages = _stage_ratios(records, paper_ms)
    out.update(stages)
    out.update(_curves(s["clouds"][1:], tracker, voxel_downsample, DEFAULT_MAX_POINTS, paper))
    return {"input_points": int(np.median([len(P) for P in s["clouds"][1:]])), "kept_points": int(np.median(kept)),
            "particles": DEFAULT_PARTICLES, "prior": user.prior, "skin": "full", "layers": user.layers,
            "recovery": user.recovery,
            **out, "fps": round(1e3 / out["ms"], 1)}


def _curves(clouds, tracker, downsample, max_points: int, paper: Interleaved) -> dict:
    """The default pipeline's frame (median of :data:`CURVE_STEPS` steps, after one warm-up step) over the
    median of the paper steps taken between them: against the points (each fused cloud subsampled at random
    to K points, a fixed seed) and against the particles (the clouds downsampled to ``max_points``)."""
    rng = np.random.default_rng(0)
    frames = clouds[:CURVE_STEPS + 1]

    def ratio(tr, pts):
        tr.step(pts[0])
        it = iter(pts[1:])
        times, steps = paper.timed(lambda: tr.step(next(it)).timings["total"], len(pts) - 1)
        return round(float(np.median(times)) / float(np.median(steps)), 3)

    out = {}
    for k in CURVE_POINTS:
        pts = [P[rng.choice(len(P), size=min(k, len(P)), replace=False)] for P in frames]
        out[f"curve_points_{k}_x"] = ratio(tracker(False), pts)
    small = [downsample(P, max_points) for P in frames]
    for n in CURVE_PARTICLES:
        out[f"curve_particles_{n}_x"] = ratio(tracker(False, n), small)
    return out
