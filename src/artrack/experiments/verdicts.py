"""Do the spatial priors help? Paired gains over the angular prior with clustered-bootstrap intervals.

A study (:mod:`artrack.experiments.study`) runs every prior on the same clips with the same trials. For one
cell — a regime, a pipeline (or an ablation of the default one), a particle count and one spatial prior
(projected or tangent; each on its own, never the better of the two, whose minimum of two noisy errors is
biased low) — the **gain** over the angular prior is

    g = 1 − exp( mean over clips of the mean over the clip's paired runs of log(E_spatial / E_angular) ),

the runs paired by clip and trial (the same filmed clouds; the filter's seed is the run key's,
:func:`artrack.experiments.sweep.run_seed`): one minus the geometric mean of the paired error ratios, every
clip weighted equally. g > 0: the spatial prior's error is lower; g = 0.1 says its error is 10 % lower on a
typical clip. Why this and not the ratio of the summed errors: the errors of a study's clips span more than
an order of magnitude (a walk the paper's filter loses is 30 cm off, an arm motion 3 cm), and a ratio of
sums lets the few clips with the largest errors decide the verdict for every motion; a ratio is
scale-free, so each clip says as much as any other, and a verdict that holds is one that holds across the
clips — the one to expect on clips of other motions. The log makes the mean of ratios symmetric (a prior
twice as good and one twice as bad cancel), unlike the arithmetic mean of ratios. The same for the
smoothness S.

The **95 % interval** is a percentile interval of a two-stage clustered bootstrap (:func:`bootstrap_gain`):
draw the clips with replacement, then, within each drawn clip, its paired trials with replacement, and
recompute g; B resamples (:data:`BOOTSTRAP` by default) from an explicit :class:`numpy.random.Generator`
seeded by the study's seed and the cell's name, so an interval is the same on every machine and does not
depend on which other cells exist. Resampling the clips first gives the clip-to-clip variation its due: a
gain carried by one clip gives a wide interval, not a confident verdict.

The **verdict** (:func:`verdict`): "helps" when the interval's low end is above 0, "hurts" when its high
end is below 0, otherwise "no detectable difference". The ablation rows (:func:`ablation_verdicts`) use
the same statistic for what a part of the default pipeline buys: g = 1 − the geometric mean of
E_full / E_part-off, paired on the clip, prior, particle count and trial (the very same seed).
"""

from __future__ import annotations

import hashlib
import math

import numpy as np

from ..errors import ArgumentError

__all__ = ["BOOTSTRAP", "LEVEL", "SPATIAL", "VERDICT_KEYS", "ABLATION_KEYS", "METRICS", "pairs_by_clip",
           "bootstrap_gain", "verdict", "prior_verdicts", "ablation_verdicts", "verdicts_document",
           "cell_seed"]

#: bootstrap resamples of a cell's interval
BOOTSTRAP = 2000
#: the intervals' coverage
LEVEL = 0.95
#: the spatial priors judged against the angular one, each on its own
SPATIAL = ("projected", "tangent")
#: the metrics judged (lower is better for both): E (Eq. 10) and S (Eq. 11)
METRICS = ("error_m", "smoothness_m")
#: the keys of a prior verdict row (verdicts.json "verdicts")
VERDICT_KEYS = ("regime", "pipeline", "ablate", "prior", "particles", "metric", "gain", "ci_low", "ci_high",
                "verdict", "clips", "seeds")
#: the keys of an ablation row (verdicts.json "ablations")
ABLATION_KEYS = ("regime", "pipeline", "ablate", "prior", "particles", "metric", "gain", "ci_low", "ci_high",
                 "verdict", "clips", "seeds")


def cell_seed(seed: int, *name) -> np.random.SeedSequence:
    """The bootstrap's seed of one cell: a child of ``seed`` addressed by a fixed hash of the cell's name."""
    h = hashlib.sha256("\0".join(map(str, name)).encode("utf-8")).digest()
    return np.random.SeedSequence(int(seed), spawn_key=(int.from_bytes(h[:4], "big"),))


def verdict(low: float, high: float) -> str:
    """"helps" (the interval above 0), "hurts" (below 0) or "no detectable difference"."""
    if math.isfinite(low) and low > 0:
        return "helps"
    if math.isfinite(high) and high < 0:
        return "hurts"
    return "no detectable difference"


def pairs_by_clip(ref_rows, new_rows, metric: str) -> dict:
    """``{clip: (ref (k,), new (k,))}``: the runs paired by (clip, trial) that both sides have."""
    def index(rows):
        out = {}
        for r in rows:
            key = (r["clip"], int(r["trial"]))
            if key in out:
                raise ArgumentError(f"two runs of clip {key[0]!r}, trial {key[1]} in one cell")
            out[key] = float(r[metric])
        return out

    a, b = index(ref_rows), index(new_rows)
    out: dict = {}
    for key in sorted(set(a) & set(b)):
        out.setdefault(key[0], ([], []))
        out[key[0]][0].append(a[key])
        out[key[0]][1].append(b[key])
    return {c: (np.array(x), np.array(y)) for c, (x, y) in out.items()}


def bootstrap_gain(pairs: dict, *, resamples: int = BOOTSTRAP, rng: np.random.Generator,
                   level: float = LEVEL) -> tuple[float, float, float]:
    """``(g, low, high)``: the gain g = 1 − exp(mean over clips of the clip's mean log(new / ref)) of
    ``pairs`` (:func:`pairs_by_clip`) and its percentile interval from the two-stage clustered bootstrap
    (clips, then trials within each clip).

    ``(g, nan, nan)`` with a single pair (nothing to resample); ``(nan, nan, nan)`` without pairs. Errors must
    be finite and positive (they are compared as ratios); an :class:`ArgumentError` otherwise.
    """
    if not 0 < level < 1:
        raise ArgumentError(f"level must be in (0, 1), got {level!r}")
    if int(resamples) < 1:
        raise ArgumentError(f"resamples must be a positive integer, got {resamples!r}")
    clips = list(pairs)
    if not clips:
        return float("nan"), float("nan"), float("nan")
    logs = []
    for c in clips:
        ref, new = (np.asarray(v, dtype=np.float64) for v in pairs[c])
        if not (np.all(np.isfinite(ref)) and np.all(np.isfinite(new)) and np.all(ref > 0) and np.all(new > 0)):
            raise ArgumentError(f"clip {c!r}: the paired errors must be finite and positive to be compared as "
                                "ratios")
        logs.append(np.log(new / ref))
    k = np.array([len(v) for v in logs])
    logr = np.zeros((len(clips), k.max()))
    for i, v in enumerate(logs):
        logr[i, :k[i]] = v
    g = 1.0 - np.exp(np.mean([v.mean() for v in logs]))
    if k.sum() < 2:
        return float(g), float("nan"), float("nan")
    B, C, K = int(resamples), len(clips), int(k.max())
    ci = rng.integers(0, C, size=(B, C))                                     # the clips drawn
    kc = k[ci]                                                               # (B, C) their trials
    ti = np.floor(rng.random((B, C, K)) * kc[:, :, None]).astype(int)        # the trials drawn (< k of the clip)
    used = np.arange(K)[None, None, :] < kc[:, :, None]                      # a clip of k trials draws k
    drawn = np.where(used, logr[ci[:, :, None], ti], 0.0).sum(axis=2) / kc   # (B, C) each drawn clip's mean
    boot = 1.0 - np.exp(drawn.mean(axis=1))
    alpha = (1.0 - level) / 2.0
    low, high = np.quantile(boot, [alpha, 1.0 - alpha])
    return float(g), float(low), float(high)


def _row(regime, pipeline, ablate, prior, n, metric, pairs, resamples, seed, level, what):
    rng = np.random.default_rng(cell_seed(seed, what, regime, pipeline, ablate, prior, n, metric))
    g, lo, hi = bootstrap_gain(pairs, resamples=resamples, rng=rng, level=level)
    return {"regime": regime, "pipeline": pipeline, "ablate": ablate, "prior": prior, "particles": int(n),
            "metric": metric, "gain": g, "ci_low": lo, "ci_high": hi, "verdict": verdict(lo, hi),
            "clips": len(pairs), "seeds": int(min((len(v[0]) for v in pairs.values()), default=0))}


def _cells(rows) -> dict:
    """``{(regime, pipeline, ablate, particles): {prior: [rows]}}``."""
    cells: dict = {}
    for r in rows:
        key = (r["regime"], r.get("pipeline", "paper"), r.get("ablate"), int(r["particles"]))
        cells.setdefault(key, {}).setdefault(r["prior"], []).append(r)
    return cells


def prior_verdicts(rows, *, resamples: int = BOOTSTRAP, seed: int = 0, level: float = LEVEL,
                   metrics=METRICS) -> list[dict]:
    """One row (:data:`VERDICT_KEYS`) per regime, pipeline, ablation, particle count, spatial prior and metric.

    ``rows``: runs with ``regime``, ``pipeline`` ("paper" if absent), ``ablate`` (None if absent), ``clip``,
    ``prior``, ``particles``, ``trial`` and the metrics. Cells without an angular prior or without pairs
    are left out; ``clips`` counts the paired clips, ``seeds`` the fewest paired trials of a clip.
    """
    out = []
    for (regime, pipeline, ablate, n), by_prior in _cells(rows).items():
        if "angular" not in by_prior:
            continue
        for prior in SPATIAL:
            if prior not in by_prior:
                continue
            for metric in metrics:
                pairs = pairs_by_clip(by_prior["angular"], by_prior[prior], metric)
                if pairs:
                    out.append(_row(regime, pipeline, ablate, prior, n, metric, pairs, resamples, seed, level,
                                    "prior"))
    return out


def ablation_verdicts(rows, *, resamples: int = BOOTSTRAP, seed: int = 0, level: float = LEVEL,
                      metrics=METRICS) -> list[dict]:
    """What each part of the default pipeline buys: one row (:data:`ABLATION_KEYS`) per ablated part, regime,
    prior (the angular one included), particle count and metric; ``gain`` = 1 − the geometric mean of the
    paired E_full / E_part-off (> 0: the full default pipeline's error is lower, the part helps), against the
    full default pipeline's runs of the same regime."""
    cells = _cells(rows)
    out = []
    for (regime, pipeline, ablate, n), by_prior in cells.items():
        if pipeline != "default" or ablate is None:
            continue
        full = cells.get((regime, "default", None, n))
        if not full:
            continue
        for prior in [p for p in ("angular",) + SPATIAL if p in by_prior and p in full]:
            for metric in metrics:
                pairs = pairs_by_clip(by_prior[prior], full[prior], metric)
                if pairs:
                    out.append(_row(regime, pipeline, ablate, prior, n, metric, pairs, resamples, seed, level,
                                    "ablation"))
    return out


def verdicts_document(rows, *, resamples: int = BOOTSTRAP, seed: int = 0, level: float = LEVEL) -> dict:
    """What ``verdicts.json`` holds: the method, the prior verdicts and the ablation rows."""
    return {"format": "artrack-verdicts", "format_version": 1,
            "gain": "1 - exp(mean over clips of the mean log(E_spatial / E_angular) of the clip's runs paired "
                    "by trial): one minus the geometric mean ratio, every clip weighted equally; > 0: the "
                    "spatial prior's error is lower",
            "ablation_gain": "1 - exp(mean over clips of the mean log(E_full default / E_part off) of the "
                             "clip's runs paired by prior and trial); > 0: the part lowers the error",
            "interval": {"level": level, "method": "percentile, two-stage clustered bootstrap: clips with "
                                                   "replacement, then trials within each clip",
                         "resamples": int(resamples), "seed": int(seed)},
            "verdict": "helps: interval above 0; hurts: interval below 0; else no detectable difference",
            "verdicts": prior_verdicts(rows, resamples=resamples, seed=seed, level=level),
            "ablations": ablation_verdicts(rows, resamples=resamples, seed=seed, level=level)}
