"""Do library priors generalise? Leave-one-clip-out, calibration and walking studies (issue 11).

Every study tracks clips with priors from a :class:`~artrack.priors.library.pooled.PriorLibrary`
learned WITHOUT the tracked clip (leave-one-clip-out: the library of all the
other clips), and compares with the paper's protocol (variances learned from
the tracked clip itself) or with the uncalibrated library:

* ``loo``: library vs the clip's own variances, per clip and prior (ratio of E), the same library with
  per-particle, per-limb spread (:class:`~artrack.priors.state.limbscale.PerLimbLibrary`, source
  ``"per-limb"``), and the regime library of the other clips (:mod:`artrack.priors.library.regimes`, source
  ``"regimes"``: its regime chosen from the clouds, with each regime's dynamics unless ``dynamics`` is given);
* ``calibration``: calibrated vs uncalibrated library, per clip, prior and particle count;
* ``seeds``: one prior over several filter seeds (E and the worst frame's error);
* ``dynamics``: random walk vs constant velocity (which should be the default);
* ``layers``: the annealed layers of :mod:`artrack.filter.annealed`, K = 1 … :data:`LAYERS` at the same
  particle count N and at the same cost (K layers of N // K particles against one layer of N).

:func:`run_study` returns JSON-ready rows; ``artrack learn --evaluate STUDY``
runs it on the shared clips (or any) and writes them, so every number in the
issue's note can be regenerated. Bounded: ``frames`` and ``particles`` keep each
run short; the clips' fits and the held-out libraries are computed once.
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import ArgumentError, short
from ..tracking.config import TrackConfig, user_config
from ..tracking.clip import prepare_clip
from ..tracking.run import run_tracking

__all__ = ["STUDIES", "SETTINGS", "split_start", "read_from_start", "clip_name", "training_set", "held_out_library",
           "run_study", "summary", "ROW_KEYS", "check_rows", "PAIRED", "paired_verdicts"]

STUDIES = ("loo", "calibration", "seeds", "dynamics", "layers")
#: the tracker's settings a study runs with: "paper" (one layer, no recovery: the filter of the paper, the
#: priors' sources compared as they are) or "user" (``artrack track``'s: :func:`.run.user_config`, its
#: annealed layers and body-part recovery; the clip-learned priors then get the same skin, rays and trunk
#: prior as the library's, so that only the variances' source differs)
SETTINGS = ("paper", "user")
#: the layer counts the ``layers`` study compares
LAYERS = (1, 2, 3)
#: how a held-out library's global calibration factor is chosen
FACTOR_CRITERIA = ("energy", "tracking")


def split_start(spec) -> tuple[str, int]:
    """``"PATH@N"`` -> (PATH, N): the clip read from frame N (e.g. @1 skips a CMU file's T-pose); a path
    without "@" starts at 0."""
    path, _, start = str(spec).rpartition("@")
    if not path or "/" in start or os.sep in start:  # no "@", or one inside a folder's name
        return str(spec), 0
    try:
        n = int(start)
    except ValueError:
        raise ArgumentError(f"{spec}: the start frame after '@' must be an integer") from None
    if n < 0:
        raise ArgumentError(f"{spec}: the start frame must be >= 0")
    return path, n


def read_from_start(spec):
    """``(PATH, Motion)``: the BVH file of ``"PATH@N"`` (see :func:`split_start`), read from frame N."""
    from ..io.bvh import read_bvh

    path, start = split_start(spec)
    motion = read_bvh(path)
    return path, (motion.slice(start) if start else motion)


def clip_name(spec) -> str:
    """The name a study gives the clip ``spec`` (its file's stem, without any "@N")."""
    return os.path.splitext(os.path.basename(split_start(spec)[0]))[0]


def training_set(paths, progress=None) -> dict:
    """``{clip name: TrainingClip}`` for BVH ``paths`` (fitted once; "PATH@N" starts at frame N)."""
    from ..priors.library.pooled import prepare_training

    out = {}
    for spec in paths:
        path, motion = read_from_start(spec)
        if progress:
            progress(f"fitting {path}")
        c = prepare_training(motion)
        out[c.name] = c
    return out


def held_out_library(training: dict, held: str, *, calibrate: bool = True, seed: int = 0,
                     calibration_frames: int = 120, calibration_samples: int = 6, factor: str = "energy",
                     paths: dict | None = None, velocity: str | None = None, progress=None):
    """The library of every clip of ``training`` but ``held`` (which it never sees).

    ``factor``: how the calibration's global factor is chosen — "energy" (the one-step energy score,
    :mod:`artrack.priors.library.calibration`) or "tracking" (tracking error, leave-one-clip-out over the
    remaining clips, :mod:`.factor`; needs ``paths``, ``{clip name: BVH path}``). ``velocity``: the DoFs
    with a velocity ("root" or "all"; default the library's).
    """
    from ..priors.library.pooled import DEFAULT_VELOCITY_SCOPE, fit_library

    if held not in training:
        raise ArgumentError(f"no clip {held!r} among {sorted(training)}")
    if factor not in FACTOR_CRITERIA:
        raise ArgumentError(f"factor must be one of {', '.join(FACTOR_CRITERIA)}, got {short(factor)}")
    rest = {n: c for n, c in training.items() if n != held}
    lib = fit_library(list(rest.values()), calibrate=calibrate, seed=seed, calibration_frames=calibration_frames,
                      calibration_samples=calibration_samples, velocity=velocity or DEFAULT_VELOCITY_SCOPE)
    if calibrate and factor == "tracking":
        from .factor import choose_factor_by_tracking

        if paths is None:
            raise ArgumentError("choosing the factor by tracking needs the clips' paths")
        lib = choose_factor_by_tracking(lib, rest, paths, progress=progress)
    return lib


def _config(settings: str, source: str, prior: str, particles: int, layers: int | None) -> TrackConfig:
    """The tracker's settings of one run of a study (:data:`SETTINGS`); ``layers`` None: the settings'."""
    if settings == "paper":
        return TrackConfig.paper(prior=prior, particles=particles, layers=layers or 1)
    extras = {"head": "measured", "rays": "camera", "trunk": "on", "library": "clip"} if source == "clip" else {}
    if layers is not None:
        extras["layers"] = layers
    return user_config(prior=prior, particles=particles, **extras)


#: the fields every row of a study carries that :func:`summary` and :func:`paired_verdicts` read
ROW_KEYS = ("clip", "prior", "particles", "seed", "source", "dynamics", "error_m", "max_frame_error_m")


def check_rows(rows, where) -> None:
    """An :class:`ArgumentError` naming ``where`` (a file) and the first row that lacks one of
    :data:`ROW_KEYS`, or that is not a list of objects; nothing for a study's own rows."""
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        raise ArgumentError(f"{where}: not the rows of an artrack learn --evaluate study (rows is not a list "
                            f"of objects)")
    for i, r in enumerate(rows):
        missing = [k for k in ROW_KEYS if k not in r]
        if missing:
            raise ArgumentError(f"{where}: row {i} has no {', '.join(missing)}")


def _row(clip, prior, particles, seed, source, dynamics, result):
    m = result.metrics
    return {"clip": clip.name, "prior": prior, "particles": particles, "seed": seed, "source": source,
            "dynamics": m.get("dynamics", dynamics), "regime": m.get("regime", {}).get("regime"), "layers": m["config"]["layers"], "frames": m["frames"], "error_m": m["error_m"],
            "seconds_per_frame": m["seconds_per_frame"],
            "max_frame_error_m": m["max_frame_error_m"],
            "per_limb_error_m": {k: v["error_m"] for k, v in m["per_limb"].items()},
            "out_of_view_frames": len(m.get("out_of_view_frames", [])),
            "camera": m.get("camera_placement", {}).get("mode")}


def run_study(study: str, paths, *, priors=("angular", "projected", "tangent"), particles=(250,), seeds=(0,),
              frames: int | None = 60, dynamics: str | None = None, clips=None, factor: str = "energy",
              velocity: str | None = None, cache=None, settings: str = "paper", progress=None) -> list:
    """Rows (dicts) of one study over the BVH ``paths`` (see the module docstring).

    ``clips``: names of the clips to track (default all of ``paths``; the libraries always learn from all
    but the tracked one). ``dynamics``: the library priors' dynamics (default the library default).
    ``factor``: "energy" (the libraries as :func:`held_out_library` calibrates them) or "tracking" (each
    held-out library's global factor then chosen by the OTHER clips' tracking errors at 50 particles, one
    pass over every clip: :func:`.factor.factor_table`; the calibration study then compares both).
    ``velocity``: the DoFs with a velocity. ``cache``: a folder where the held-out libraries are kept
    (``without-NAME.json``) and read back on the next study. ``settings``: "paper" or "user"
    (:data:`SETTINGS`); with "user" the ``loo`` study compares the regime library (what ``artrack track``
    uses) with the clip's own variances, each tracked as ``artrack track`` tracks.
    """
    import warnings

    from ..priors.library.pooled import DEFAULT_DYNAMICS, load_library, save_library
    from ..priors.library.per_limb import PerLimbLibrary
    if study not in STUDIES:
        raise ArgumentError(f"study must be one of {', '.join(STUDIES)}, got {short(study)}")
    dyn = DEFAULT_DYNAMICS if dynamics is None else dynamics
    if factor not in FACTOR_CRITERIA:
        raise ArgumentError(f"factor must be one of {', '.join(FACTOR_CRITERIA)}, got {short(factor)}")
    if settings not in SETTINGS:
        raise ArgumentError(f"settings must be one of {', '.join(SETTINGS)}, got {short(settings)}")
    training = training_set(paths, progress)
    names = [clip_name(p) for p in paths]
    todo = names if clips is None else [n for n in names if n in set(clips)]
    libraries, prepared = {}, {}

    def held_out(kind, name, fit, load, save):
        """The ``kind`` library of every clip but ``name``: from memory, the cache folder, or ``fit()``."""
        key = (kind, name)
        if key not in libraries:
            path = None if cache is None else os.path.join(str(cache), f"{kind}without-{name}-{velocity or 'root'}.json")
            if path is not None and os.path.isfile(path):
                libraries[key] = load(path)
            else:
                if progress:
                    progress(f"{kind or 'library '}without {name}".replace("-", " "))
                libraries[key] = fit()
                if path is not None:
                    from ..io.outputs import check_output_file

                    os.makedirs(str(cache), exist_ok=True)
                    check_output_file(path, option="--cache")  # never over a user's or a special file
                    save(libraries[key], path)
        return libraries[key]

    def library_without(name):
        return held_out("", name, lambda: held_out_library(training, name, velocity=velocity), load_library,
                        save_library)

    def regimes_without(name):
        """The regime library of every clip but ``name`` (:mod:`artrack.priors.library.regimes`): calibrated
        as ``artrack learn --regimes`` calibrates with the user's settings, on fewer frames otherwise."""
        from ..priors.library.files import load_prior_library
        from ..priors.library.regimes import fit_regimes, save_regimes

        rest = [c for n, c in training.items() if n != name]
        if settings == "user":
            return held_out("regimes-learn-", name, lambda: fit_regimes(rest), load_prior_library, save_regimes)
        return held_out("regimes-", name, lambda: fit_regimes(rest, calibration_frames=120, calibration_samples=6),
                        load_prior_library, save_regimes)

    def clip_of(name):
        if name not in prepared:
            path, start = split_start(paths[names.index(name)])
            prepared[name] = prepare_clip(path, frames, start=start)
        return prepared[name]

    table = None
    if factor == "tracking":
        # one pass: every clip tracked by its own held-out library at every factor; the factor of the
        # library without h is then chosen on the other clips' rows (experiments/factor.py)
        from .factor import factor_table

        table = factor_table({n: library_without(n) for n in names}, {n: clip_of(n) for n in names},
                             priors=priors, dynamics=(dyn,), progress=progress)
    rows = []
    for name in names:
        if name not in todo:
            continue
        # the user's loo study tracks with the regime library alone: no pooled library to fit
        lib = None if (study == "loo" and settings == "user") else library_without(name)
        energy = lib
        if table is not None:
            from .factor import factor_without, with_factor

            for prior in priors:
                lib = with_factor(lib, prior, dyn, factor_without(table, name, prior, dyn),
                                  "tracking error of the other clips (leave-one-out, one pass)")
        clip = clip_of(name)
        runs = []
        for prior in priors:
            for n in particles:
                for seed in seeds:
                    if study == "loo" and settings == "user":
                        runs += [(prior, n, seed, "regimes", regimes_without(name), dynamics),
                                 (prior, n, seed, "clip", None, "random-walk")]
                    elif study == "loo":
                        runs += [(prior, n, seed, "library", lib, dyn), (prior, n, seed, "clip", None, "random-walk"),
                                 (prior, n, seed, "per-limb", PerLimbLibrary(lib), dyn),
                                 (prior, n, seed, "regimes", regimes_without(name), dynamics)]
                    elif study == "calibration":
                        runs += [(prior, n, seed, "calibrated", energy, dyn),
                                 (prior, n, seed, "uncalibrated", lib.uncalibrated(), dyn)]
                        if table is not None:
                            runs += [(prior, n, seed, "calibrated-tracking", lib, dyn)]
                    elif study == "layers":
                        # equal N, then equal cost (K likelihood evaluations of N // K particles)
                        runs += [(prior, n, seed, f"library, {k} layers", lib, dyn, k) for k in LAYERS]
                        runs += [(prior, max(1, n // k), seed, f"library, {k} layers, equal cost", lib, dyn, k)
                                 for k in LAYERS if k > 1]
                    elif study == "dynamics":
                        runs += [(prior, n, seed, "library", lib, "random-walk"),
                                 (prior, n, seed, "library", lib, "constant-velocity")]
                    else:
                        runs += [(prior, n, seed, "library", lib, dyn)]
        for prior, n, seed, source, library, d, *layers in runs:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = run_tracking(clip, _config(settings, source, prior, n, layers[0] if layers else None),
                                   seed, library=library, dynamics=d)
            rows.append(_row(clip, prior, n, seed, source, d, res))
            cal = {} if library is None else getattr(library, "calibration", {}).get(prior, {}).get(d) or {}
            rows[-1]["factor"] = cal.get("factor")
            if progress:
                r = rows[-1]
                progress(f"{name} {prior} N={n} seed={seed} {source} {r['dynamics']}: E = {100 * r['error_m']:.2f} cm "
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


#: the kinds of run each study pairs seed by seed (:func:`paired_verdicts`): (row field, kind judged, the kind
#: it is judged against); a pair whose kinds a study's rows lack yields nothing
PAIRED = {
    "calibration": (("source", "calibrated", "uncalibrated"), ("source", "calibrated-tracking", "uncalibrated")),
    "loo": (("source", "regimes", "clip"), ("source", "library", "clip")),
    "dynamics": (("dynamics", "constant-velocity", "random-walk"),),
}


def paired_verdicts(study: str, rows: list, alpha: float = 0.05) -> list:
    """Each cell's paired comparison of a study's kinds of run (:data:`PAIRED`;
    :func:`artrack.experiments.stats.paired_comparison`): is the calibrated library worse than the
    uncalibrated one on this clip, beyond what the seeds alone move? ``[]`` for a study without pairs."""
    from .stats import paired_comparison

    if study not in STUDIES:
        raise ArgumentError(f"study must be one of {', '.join(STUDIES)}, got {short(study)}")
    out = []
    for by, a, b in PAIRED.get(study, ()):
        out += paired_comparison(rows, a, b, alpha=alpha, by=by)
    return out
