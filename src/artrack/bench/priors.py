"""Benchmark section ``priors``: one full filter step of every prior, N = 1500, K = 1000, in one run.

The paper's time claim (Sec. 5, Figs. 4c and 6c): the projected prior is "only
slightly more expensive" than the angular one. The clip
``wave-both-hands_normal_001.bvh`` (the built-in motion without the data
folder) is prepared as ``artrack track`` does (1000 points a frame); for each
prior, with variances learned from the clip, a filter of 1500 particles is
started at frame 0 and stepped through the following frames, and the median
step (predict + weigh + estimate + resample) is taken. The priors are measured
in turns, ``ROUNDS`` times, and each prior's best round is kept, so a load on
the machine that comes and goes hits all of them alike. Compilation is done
before timing.

Reported: ``angular_ms``, ``projected_ms``, ``tangent_ms``, ``brownian_ms`` and
their ratios to the angular prior (``projected_over_angular`` is the claim's
number: at most 1.3), each prior's ``<prior>_predict_ms`` and ``<prior>_weigh_ms``,
and the projection's mean iterations. The projected and Brownian priors use
their default solver (``"lm-fast"``); ``projected_exact_ms`` and
``projected_exact_over_angular`` time the projected prior with the exact
``"lm"`` solver, which the sweep's paper protocol keeps for reproducibility.
"""

from __future__ import annotations

import numpy as np

from .data import bench_clip_or_builtin

N_PARTICLES = 1500
N_POINTS = 1000
N_STEPS = 12
ROUNDS = 5
PRIORS = ("angular", "projected", "tangent", "brownian", "projected_exact")


def _steps(clip, prior, likelihood):
    from ..filter import Tracker

    tr = Tracker(clip.model, prior, likelihood, N_PARTICLES, np.random.default_rng(0), clip.theta[0])
    return [tr.step(clip.points[t]) for t in range(1, clip.n_frames)]


def run() -> dict:
    from ..tracking.prior_source import learn_prior
    from ..tracking.run import make_likelihood
    from ..tracking.clip import prepare_clip

    path, name = bench_clip_or_builtin()
    clip = prepare_clip(path, N_STEPS + 1, points=N_POINTS)
    likelihood = make_likelihood(clip)
    priors = {p: learn_prior(p, clip) for p in PRIORS[:-1]}
    priors["projected_exact"] = learn_prior("projected", clip, solver="lm")
    for p in PRIORS:  # compile every kernel first
        _steps(clip, priors[p], likelihood)[:1]
    best = {p: None for p in PRIORS}
    for _ in range(ROUNDS):
        for p in PRIORS:
            recs = _steps(clip, priors[p], likelihood)
            stages = {k: 1e3 * float(np.median([r.timings[k] for r in recs])) for k in ("total", "predict", "weigh")}
            if best[p] is None or stages["total"] < best[p]["total"]:
                best[p] = stages
    out = {"clip": name, "particles": N_PARTICLES, "points": N_POINTS, "steps_timed": N_STEPS, "rounds": ROUNDS}
    for p in PRIORS:
        out[f"{p}_ms"] = round(best[p]["total"], 3)
    for p in PRIORS[1:]:
        out[f"{p}_over_angular"] = round(best[p]["total"] / best["angular"]["total"], 3)
    for p in PRIORS:
        out[f"{p}_predict_ms"] = round(best[p]["predict"], 3)
        out[f"{p}_weigh_ms"] = round(best[p]["weigh"], 3)
    for key in ("projected", "projected_exact"):
        info = priors[key].last_info
        out[f"{key}_iterations"] = round(float(np.mean(info.iterations)), 2) if info is not None else None
    out["brownian_steps"] = priors["brownian"].steps
    return out
