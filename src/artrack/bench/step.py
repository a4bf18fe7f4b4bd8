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
--points`` does: the default :data:`artrack.tracking.run.DEFAULT_PARTICLES`
particles, :data:`~artrack.tracking.run.USER_LAYERS` annealed layers and the
body-part recovery (:func:`artrack.tracking.run.user_config`); its time a
frame includes the downsampling. ``large_cloud_plain_ms`` is the same with the
paper's filter (one layer, no recovery).

A third case, ``user``, is ``artrack track CLIP.bvh``'s filter on the first clip: the default number of
particles, annealed layers, the body-part recovery and the likelihood's depth noise along the rays
(the camera's κ; ``user_no_rays_ms`` without it), the prior still learned from the clip so that only the
filter differs. Its time a frame is the median over the steps.
"""

from __future__ import annotations

import numpy as np

from .data import bench_clip_or_builtin

N_PARTICLES = 1500
N_POINTS = 1000
N_STEPS = 40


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
    out.update({f"large_cloud_{k}": v for k, v in _large_cloud(path, clip).items()})
    out.update({f"user_{k}": v for k, v in _user(clip, prior).items()})
    return out


def _user(clip, prior) -> dict:
    """``artrack track``'s step: 3 layers, the recovery, the rays and the bundled library's trunk prior
    (``ms``); without the rays (``no_rays_ms``); without the trunk prior (``no_trunk_ms``)."""
    from ..tracking.config import DEFAULT_PARTICLES, user_config
    from ..tracking.run import make_likelihood, make_tracker
    from ..tracking.likelihood_settings import weigh_trunk
    from ..priors.library.regimes import default_regimes

    config = user_config(particles=DEFAULT_PARTICLES)
    trunk = default_regimes().standing.trunk_prior
    out = {}
    for name, rays, weigh in (("ms", True, True), ("no_rays_ms", False, True), ("no_trunk_ms", True, False)):
        kappa = clip.camera.depth_noise if rays else 0.0
        lik = make_likelihood(clip, config.sigma, config.tau, 0.0, kappa)
        if weigh:
            lik = weigh_trunk(lik, trunk, clip.model)

        def tracker():
            return make_tracker(clip.model, prior, lik, config, np.random.default_rng(0), clip.theta[0],
                                clip.frame_time)

        tracker().step(clip.points[1])  # warm-up: compiles the kernels
        tr = tracker()
        total = [tr.step(clip.points[t]).timings["total"] for t in range(1, clip.n_frames)]
        out[name] = round(1e3 * float(np.median(total)), 2)
    out["depth_noise_per_m"] = clip.camera.depth_noise
    return {"particles": DEFAULT_PARTICLES, "layers": config.layers, "recovery": config.recovery,
            "trunk_prior": trunk is not None, **out}


LARGE_POINTS = 16000
LARGE_STEPS = 10


def _large_cloud(path, clip) -> dict:
    import time

    from ..tracking.config import DEFAULT_PARTICLES, TrackConfig, user_config
    from ..tracking.prior_source import learn_prior
    from ..tracking.run import make_tracker
    from ..experiments.strangers import simulate_stranger
    from ..observation.likelihood import HalfCylinderLikelihood
    from ..initialisation.person import DEFAULT_MAX_POINTS, voxel_downsample

    s = simulate_stranger(path, frames=LARGE_STEPS + 1, points=LARGE_POINTS // 8, cameras=8)
    prior = learn_prior("projected", clip)
    lik = HalfCylinderLikelihood(clip.model, None, sigma=0.10, tau=0.25, skin="full")
    user = user_config(particles=DEFAULT_PARTICLES)

    def tracker(plain):
        config = TrackConfig.paper(particles=DEFAULT_PARTICLES) if plain else user
        return make_tracker(clip.model, prior, lik, config, np.random.default_rng(0), clip.theta[0],
                            clip.frame_time)

    out = {}
    for plain in (False, True):
        tracker(plain).step(voxel_downsample(s["clouds"][1], DEFAULT_MAX_POINTS))  # warm-up
        tr = tracker(plain)
        times, kept = [], []
        for P in s["clouds"][1:]:
            t0 = time.perf_counter()
            small = voxel_downsample(P, DEFAULT_MAX_POINTS)
            tr.step(small)
            times.append(time.perf_counter() - t0)
            kept.append(len(small))
        out["plain_ms" if plain else "ms"] = round(1e3 * float(np.median(times)), 2)
    return {"input_points": int(np.median([len(P) for P in s["clouds"][1:]])), "kept_points": int(np.median(kept)),
            "particles": DEFAULT_PARTICLES, "skin": "full", "layers": user.layers, "recovery": user.recovery,
            **out, "fps": round(1e3 / out["ms"], 1)}
