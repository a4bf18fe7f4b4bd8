"""The calibration's global std factor, chosen by tracking error, leave-one-clip-out (issue 11).

:mod:`artrack.priors.library.calibration` matches every point's predicted
one-frame spread to the data's, then picks one factor g on all stds by the
one-step energy score. That score rewards the typical frame: the pooled frame
differences are heavy-tailed (a still subject most of the time, a fast limb
now and then), so the score's optimum lies BELOW moment matching (on the shared
clips under the old grid's lowest value 0.8: docs/tried-and-not-kept.md), while
a particle filter that is too narrow falls behind a fast limb and does not
come back. The issue allows the other criterion, the one that is checked:

    g* = argmin_g  mean_k log E_k(g)

where E_k(g) is the tracking error (Eq. 10) of training clip k, tracked over
its first ``frames`` frames with ``particles`` particles (the reference
count) by the prior made from a library learned WITHOUT clip k (its
variances; the per-point corrections and g come from the library being
calibrated), averaged over ``seeds``. Leave-one-clip-out keeps the choice
honest: a factor is judged on recordings whose statistics the prior did not
see, which is how a library is used. The log makes the criterion scale-free
(a clip tracked to 2 cm counts as much as a run tracked to 30 cm), and a lost
track costs as much as it should.

The clips are tracked by the filter the library will serve: ``config``, by default the user's
(:func:`artrack.tracking.run.user_config`: annealed layers, the body-part recovery, the measured head,
the rays) at the reference count. A factor chosen under the paper's one-layer filter is not the one a
filter that searches every frame needs: the search, not only the prior's spread, sets how far a particle
reaches.

Cost: clips × factors × seeds tracking runs of ``frames`` frames; at the
default 50 particles, 30 frames and one seed, a few seconds a clip and factor.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np

from ..errors import ArgumentError

__all__ = ["TRACKING_FACTORS", "REFERENCE_PARTICLES", "choose_factor_by_tracking", "best_factor", "factor_table",
           "factor_without", "with_factor"]

#: the global std factors tried (wider than the energy score's grid: its optimum lay under 0.8)
TRACKING_FACTORS = (0.6, 0.8, 1.0, 1.25, 1.5, 2.0)
#: the reference particle count of the criterion (the cheap end, where a too-narrow prior loses the body)
REFERENCE_PARTICLES = 50


def best_factor(errors: dict) -> float:
    """The factor with the lowest mean log error: ``errors`` maps factor -> list of errors (m, > 0).

    Ties go to the factor nearest 1 (moment matching)."""
    if not errors:
        raise ArgumentError("no factors to choose from")
    score = {}
    for g, e in errors.items():
        e = np.asarray(e, dtype=float)
        if e.size == 0 or not np.all(np.isfinite(e) & (e > 0)):
            raise ArgumentError(f"factor {g}: errors must be finite and positive, got {e.tolist()}")
        score[float(g)] = float(np.mean(np.log(e)))
    return min(score, key=lambda g: (score[g], abs(np.log(g))))


def _config(config, prior: str, particles: int):
    """The criterion's filter: ``config`` (default the user's) with ``prior`` and ``particles``."""
    from ..tracking.config import user_config

    base = user_config() if config is None else config
    return replace(base, prior=prior, particles=int(particles))


def _filter_name(config) -> str:
    c = _config(config, "projected", 1)
    extras = [f"{c.layers} layer(s)"] + (["the recovery"] if c.recovery else []) + [f"rays {c.rays}"]
    return "filter: " + ", ".join(extras)


def _with_factor(lib, name, dynamics, g):
    cal = {k: {d: dict(c) for d, c in v.items()} for k, v in lib.calibration.items()}
    cal[name][dynamics]["factor"] = float(g)
    return replace(lib, calibration=cal)


def choose_factor_by_tracking(lib, training: dict, paths: dict, *, priors=("angular", "projected", "tangent"),
                              dynamics=("constant-velocity",), factors=TRACKING_FACTORS,
                              particles: int = REFERENCE_PARTICLES, frames: int = 30, seeds=(0,),
                              progress=None, config=None):
    """``lib`` with the global factor of ``priors`` × ``dynamics`` chosen by leave-one-clip-out tracking.

    Parameters
    ----------
    lib : a calibrated :class:`~artrack.priors.library.pooled.PriorLibrary` learned from ``training``
    training : ``{clip name: TrainingClip}`` (what ``lib`` was learned from; two at least)
    paths : ``{clip name: BVH path or Motion}`` of the same clips, to film and track
    factors, particles, frames, seeds : the criterion's grid, reference count, window and filter seeds
    config : the filter's :class:`~artrack.tracking.run.TrackConfig` (its prior and particle count are set
        here); default :func:`~artrack.tracking.run.user_config`

    The calibration entry of every prior and dynamics gets ``factor`` g*, ``criterion``, and
    ``tracking_log_error`` ``{g: mean log E}`` (E in metres).
    """
    from ..priors.library.pooled import fit_library
    from ..tracking.clip import prepare_clip
    from ..tracking.run import run_tracking

    names = [n for n in training if n in paths]
    if len(names) < 2:
        raise ArgumentError("choosing the factor by tracking needs at least two training clips with paths")
    for name in priors:
        for dyn in dynamics:
            if not lib.calibration.get(name, {}).get(dyn):
                raise ArgumentError(f"the library has no calibration for {name} ({dyn}) to choose a factor for")
    out = lib
    held = {}
    for k in names:
        rest = fit_library([training[n] for n in names if n != k], calibrate=False)
        held[k] = (replace(rest, calibration=lib.calibration), prepare_clip(paths[k], frames))
    for name in priors:
        for dyn in dynamics:
            errors = {float(g): [] for g in factors}
            for g in factors:
                for k in names:
                    inner, clip = held[k]
                    inner = _with_factor(inner, name, dyn, g)
                    for seed in seeds:
                        with warnings.catch_warnings():
                            warnings.simplefilter("ignore")
                            res = run_tracking(clip, _config(config, name, particles), seed,
                                               library=inner, dynamics=dyn, warm_up=False)
                        errors[float(g)].append(max(float(res.metrics["error_m"]), 1e-6))
                if progress:
                    progress(f"factor {g:g} {name} ({dyn}): mean log E = {np.mean(np.log(errors[float(g)])):.3f}")
            best = best_factor(errors)
            out = _with_factor(out, name, dyn, best)
            out.calibration[name][dyn].update({
                "criterion": f"tracking error, leave-one-clip-out over the training clips ({particles} particles, "
                             f"first {frames} frames, {len(seeds)} seed(s), {_filter_name(config)}): min mean log E",
                "tracking_log_error": {str(g): float(np.mean(np.log(e))) for g, e in errors.items()}})
    return out


def factor_table(libraries: dict, clips: dict, *, priors=("angular", "projected", "tangent"),
                 dynamics=("constant-velocity",), factors=TRACKING_FACTORS, particles: int = REFERENCE_PARTICLES,
                 seeds=(0,), progress=None, config=None) -> dict:
    """``{prior: {dynamics: {g: {clip: mean E}}}}``: each clip tracked by ITS held-out library at every factor.

    ``libraries`` maps clip name -> the calibrated library learned without that clip; ``clips`` maps the
    same names -> prepared clips (:func:`artrack.tracking.run.prepare_clip`) to track. One pass serves
    every held-out clip h of a leave-one-out study (:func:`factor_without`): choosing h's factor from the
    other clips' rows never tracks h (h's statistics are in those clips' libraries, though — an
    approximation of the nested choice that :func:`choose_factor_by_tracking` makes, at 1/K of its cost).
    ``config``: the filter, as for :func:`choose_factor_by_tracking`.
    """
    from ..tracking.run import run_tracking

    table = {}
    for name in priors:
        for dyn in dynamics:
            per = table.setdefault(name, {}).setdefault(dyn, {})
            for g in factors:
                row = per.setdefault(float(g), {})
                for k, clip in clips.items():
                    inner = _with_factor(libraries[k], name, dyn, g)
                    e = []
                    for seed in seeds:
                        with warnings.catch_warnings():
                            warnings.simplefilter("ignore")
                            res = run_tracking(clip, _config(config, name, particles), seed,
                                               library=inner, dynamics=dyn, warm_up=False)
                        e.append(max(float(res.metrics["error_m"]), 1e-6))
                    row[k] = float(np.mean(e))
                if progress:
                    progress(f"factor {g:g} {name} ({dyn}): mean log E = {np.mean(np.log(list(row.values()))):.3f}")
    return table


def factor_without(table: dict, held: str, name: str, dynamics: str) -> float:
    """The factor :func:`best_factor` picks for ``name`` × ``dynamics`` from every clip of ``table`` but ``held``."""
    per = table[name][dynamics]
    return best_factor({g: [e for k, e in row.items() if k != held] for g, row in per.items()})


def with_factor(lib, name: str, dynamics: str, g: float, criterion: str):
    """``lib`` with the global factor of ``name`` × ``dynamics`` set to ``g`` and its ``criterion`` recorded."""
    out = _with_factor(lib, name, dynamics, g)
    out.calibration[name][dynamics]["criterion"] = criterion
    return out
