"""Do library priors generalise? Leave-one-clip-out, calibration and walking studies (issue 11).

Every study tracks clips with priors from a :class:`~artrack.models.priors.library.PriorLibrary`
learned WITHOUT the tracked clip (leave-one-clip-out: the library of all the
other clips), and compares with the paper's protocol (variances learned from
the tracked clip itself) or with the uncalibrated library:

* ``loo``: library vs the clip's own variances, per clip and prior (ratio of E), and the same library with
  per-particle, per-limb spread (:class:`~artrack.models.priors.limbscale.PerLimbLibrary`, source
  ``"per-limb"``);
* ``calibration``: calibrated vs uncalibrated library, per clip, prior and particle count;
* ``seeds``: one prior over several filter seeds (E and the worst frame's error);
* ``dynamics``: random walk vs constant velocity (which should be the default).

:func:`run_study` returns JSON-ready rows; ``artrack learn --evaluate STUDY``
runs it on the shared clips (or any) and writes them, so every number in the
issue's note can be regenerated. Bounded: ``frames`` and ``particles`` keep each
run short; the clips' fits and the held-out libraries are computed once.
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import ArgumentError
from .run import TrackConfig, prepare_clip, run_tracking

__all__ = ["STUDIES", "training_set", "held_out_library", "run_study"]

STUDIES = ("loo", "calibration", "seeds", "dynamics")


def training_set(paths, progress=None) -> dict:
    """``{clip name: TrainingClip}`` for BVH ``paths`` (fitted once)."""
    from ..io.bvh import read_bvh
    from ..models.priors.library import prepare_training

    out = {}
    for p in paths:
        if progress:
            progress(f"fitting {p}")
        c = prepare_training(read_bvh(p))
        out[c.name] = c
    return out


def held_out_library(training: dict, held: str, *, calibrate: bool = True, seed: int = 0,
                     calibration_frames: int = 120, calibration_samples: int = 6):
    """The library of every clip of ``training`` but ``held`` (which it never sees)."""
    from ..models.priors.library import fit_library

    if held not in training:
        raise ArgumentError(f"no clip {held!r} among {sorted(training)}")
    rest = [c for n, c in training.items() if n != held]
    return fit_library(rest, calibrate=calibrate, seed=seed, calibration_frames=calibration_frames,
                       calibration_samples=calibration_samples)


def _row(clip, prior, particles, seed, source, dynamics, result):
    m = result.metrics
    return {"clip": clip.name, "prior": prior, "particles": particles, "seed": seed, "source": source,
            "dynamics": dynamics, "frames": m["frames"], "error_m": m["error_m"],
            "max_frame_error_m": m["max_frame_error_m"],
            "per_limb_error_m": {k: v["error_m"] for k, v in m["per_limb"].items()},
            "out_of_view_frames": len(m.get("out_of_view_frames", [])),
            "camera": m.get("camera_placement", {}).get("mode")}


def run_study(study: str, paths, *, priors=("angular", "projected", "tangent"), particles=(250,), seeds=(0,),
              frames: int | None = 60, dynamics: str | None = None, clips=None, progress=None) -> list:
    """Rows (dicts) of one study over the BVH ``paths`` (see the module docstring).

    ``clips``: names of the clips to track (default all of ``paths``; the libraries always learn from all
    but the tracked one). ``dynamics``: the library priors' dynamics (default the library default).
    """
    import warnings

    from ..models.priors.library import DEFAULT_DYNAMICS
    from ..models.priors.limbscale import PerLimbLibrary

    if study not in STUDIES:
        raise ArgumentError(f"study must be one of {', '.join(STUDIES)}, got {study!r}")
    dyn = DEFAULT_DYNAMICS if dynamics is None else dynamics
    training = training_set(paths, progress)
    names = [os.path.splitext(os.path.basename(str(p)))[0] for p in paths]
    todo = names if clips is None else [n for n in names if n in set(clips)]
    rows = []
    for name, path in zip(names, paths):
        if name not in todo:
            continue
        if progress:
            progress(f"library without {name}")
        lib = held_out_library(training, name)
        clip = prepare_clip(path, frames)
        runs = []
        for prior in priors:
            for n in particles:
                for seed in seeds:
                    if study == "loo":
                        runs += [(prior, n, seed, "library", lib, dyn), (prior, n, seed, "clip", None, "random-walk"),
                                 (prior, n, seed, "per-limb", PerLimbLibrary(lib), dyn)]
                    elif study == "calibration":
                        runs += [(prior, n, seed, "calibrated", lib, dyn),
                                 (prior, n, seed, "uncalibrated", lib.uncalibrated(), dyn)]
                    elif study == "dynamics":
                        runs += [(prior, n, seed, "library", lib, "random-walk"),
                                 (prior, n, seed, "library", lib, "constant-velocity")]
                    else:
                        runs += [(prior, n, seed, "library", lib, dyn)]
        for prior, n, seed, source, library, d in runs:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = run_tracking(clip, TrackConfig(prior=prior, particles=n), seed, library=library, dynamics=d)
            rows.append(_row(clip, prior, n, seed, source, d, res))
            if progress:
                r = rows[-1]
                progress(f"{name} {prior} N={n} seed={seed} {source} {d}: E = {100 * r['error_m']:.2f} cm "
                         f"(max {100 * r['max_frame_error_m']:.1f} cm)")
    return rows


def summary(rows: list) -> list:
    """Mean E per (clip, prior, particles, source, dynamics) over seeds: ``[(key..., mean E, max frame E)]``."""
    groups = {}
    for r in rows:
        key = (r["clip"], r["prior"], r["particles"], r["source"], r["dynamics"])
        groups.setdefault(key, []).append(r)
    return [key + (float(np.mean([r["error_m"] for r in g])), float(max(r["max_frame_error_m"] for r in g)))
            for key, g in groups.items()]
