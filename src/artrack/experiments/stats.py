"""Statistics of a set of runs: means and spreads over trials, the ordering of the priors, equal compute,
and two kinds of run compared seed by seed (:func:`paired_comparison`).

Rows are dicts with at least ``clip``, ``prior``, ``particles``, ``trial`` and
the :data:`METRICS`; they come from a sweep's run files
(:func:`artrack.experiments.sweep.read_results`) or from any other source.
"""

from __future__ import annotations

import numpy as np

from ..errors import ArgumentError
from ..tracking.config import PRIOR_NAMES

METRICS = ("error_m", "smoothness_m", "seconds_per_frame", "mean_ess")


def summarise(rows: list[dict]) -> dict:
    """``{clip: {prior: {particles: {metric: (mean, sd, n)}}}}``; sd over trials (ddof 1, 0 for one trial)."""
    groups: dict = {}
    for r in rows:
        groups.setdefault(r["clip"], {}).setdefault(r["prior"], {}).setdefault(int(r["particles"]), []).append(r)
    out: dict = {}
    for clip, by_prior in groups.items():
        out[clip] = {}
        for prior in [p for p in PRIOR_NAMES if p in by_prior]:
            out[clip][prior] = {}
            for n in sorted(by_prior[prior]):
                rs = by_prior[prior][n]
                out[clip][prior][n] = {}
                for m in METRICS:
                    v = np.array([float(r[m]) for r in rs])
                    sd = float(v.std(ddof=1)) if len(v) > 1 else 0.0
                    out[clip][prior][n][m] = (float(v.mean()), sd, len(v))
    return out


def _order(values: dict) -> str:
    """'a < b < c' by increasing value ('=' for exact ties)."""
    items = sorted(values.items(), key=lambda kv: (kv[1], PRIOR_NAMES.index(kv[0])))
    s = items[0][0]
    for (_, v0), (p, v) in zip(items, items[1:]):
        s += (" = " if v == v0 else " < ") + p
    return s


def orderings(summary_clip: dict, metric: str = "error_m") -> dict:
    """``{particles: 'projected < tangent < angular'}`` by mean ``metric``, where every prior has runs."""
    priors = list(summary_clip)
    counts = sorted(set.intersection(*(set(summary_clip[p]) for p in priors))) if priors else []
    return {n: _order({p: summary_clip[p][n][metric][0] for p in priors}) for n in counts}


def equal_compute(summary_clip: dict, n_budgets: int = 4) -> dict:
    """Error of each prior at equal running time.

    Each prior's mean error is interpolated linearly in log(seconds per frame)
    between its particle counts, at ``n_budgets`` budgets spaced
    geometrically over the range of times every prior covers. Returns
    ``{"budgets": [...], "error": {prior: [...]}, "overlap": bool}``; with no
    common range, the budgets are each prior's measured times and a prior's
    entry is its best error among runs at or under the budget (None: no run
    that fast).
    """
    priors = list(summary_clip)
    curves = {}
    for p in priors:
        pts = sorted((summary_clip[p][n]["seconds_per_frame"][0], summary_clip[p][n]["error_m"][0])
                     for n in summary_clip[p])
        curves[p] = (np.array([t for t, _ in pts]), np.array([e for _, e in pts]))
    if not curves:
        return {"budgets": [], "error": {}, "overlap": False}
    lo = max(float(t.min()) for t, _ in curves.values())
    hi = min(float(t.max()) for t, _ in curves.values())
    if lo < hi and all(len(t) > 1 for t, _ in curves.values()):
        budgets = np.geomspace(lo, hi, n_budgets)
        err = {p: [float(np.interp(np.log(b), np.log(t), e)) for b in budgets] for p, (t, e) in curves.items()}
        return {"budgets": [float(b) for b in budgets], "error": err, "overlap": True}
    budgets = sorted({float(x) for t, _ in curves.values() for x in t})
    err = {}
    for p, (t, e) in curves.items():
        err[p] = [float(e[t <= b + 1e-15].min()) if np.any(t <= b + 1e-15) else None for b in budgets]
    return {"budgets": budgets, "error": err, "overlap": False}


def sensitivity(rows: list[dict]) -> dict:
    """``{clip: {prior: {particles: {factor: {metric: (mean, sd, n)}}}}}`` of sensitivity runs (rows with a
    ``factor``: every standard deviation of the prior × that factor)."""
    out: dict = {}
    for r in rows:
        if not r.get("factor"):
            continue
        out.setdefault(r["clip"], {}).setdefault(r["prior"], {}).setdefault(int(r["particles"]), {}) \
            .setdefault(float(r["factor"]), []).append(r)
    for clip, by_prior in out.items():
        for prior in list(by_prior):
            for n, by_f in by_prior[prior].items():
                for f, rs in by_f.items():
                    cell = {}
                    for m in ("error_m", "smoothness_m"):
                        v = np.array([float(r[m]) for r in rs])
                        cell[m] = (float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else 0.0, len(v))
                    by_f[f] = cell
        out[clip] = {p: by_prior[p] for p in PRIOR_NAMES if p in by_prior}
    return out


def paired_comparison(rows: list[dict], a: str, b: str, metric: str = "error_m", alpha: float = 0.05,
                      by: str = "source") -> list[dict]:
    """Whether runs of kind ``a`` are worse than the same runs of kind ``b``, beyond the seeds' noise.

    ``rows`` with ``clip``, ``prior``, ``particles``, a ``seed`` (or ``trial``), ``metric`` and ``by`` (e.g.
    ``source``: "calibrated" / "uncalibrated"). Runs are paired by seed within each (clip, prior, particles):
    the filter's noise is shared by the pair, so the difference d_s = metric_a − metric_b says more than
    either mean. For each cell: ``seeds`` (pairs), ``mean_a``, ``mean_b``, ``difference`` (mean d, in the
    metric's unit), ``se`` (its standard error, ddof 1), ``a_better`` (pairs with d < 0), ``p_worse`` and
    ``p_better`` (one-sided paired t-tests of d > 0 and d < 0), and ``verdict``: "worse" or "better" at the
    one-sided level ``alpha``, "within noise" otherwise, "one seed" when there is a single pair (no
    spread to judge by). Equal differences in every pair (zero spread) count as significant unless they
    are zero. Cells with no pair are left out; ``rows`` of other kinds are ignored.
    """
    from scipy.stats import t as student_t

    if not 0 < alpha < 1:
        raise ArgumentError(f"alpha must be in (0, 1), got {alpha!r}")
    if a == b:
        raise ArgumentError(f"compare two different kinds of run, got {a!r} twice")
    cells: dict = {}
    for r in rows:
        if r.get(by) not in (a, b):
            continue
        seed = r.get("seed", r.get("trial"))
        if seed is None or metric not in r:
            raise ArgumentError(f"a row without a seed (or trial) or without {metric!r}: {sorted(r)}")
        key = (r["clip"], r["prior"], int(r["particles"]))
        per = cells.setdefault(key, {a: {}, b: {}})[r[by]]
        if seed in per:
            raise ArgumentError(f"two {r[by]!r} rows of {key} with seed {seed}: pair them by one seed each")
        per[seed] = float(r[metric])
    out = []
    for (clip, prior, n), per in cells.items():
        seeds = sorted(set(per[a]) & set(per[b]))
        if not seeds:
            continue
        va, vb = (np.array([per[kind][s] for s in seeds]) for kind in (a, b))
        d = va - vb
        mean = float(d.mean())
        k = len(d)
        if k < 2:
            se = p_worse = p_better = float("nan")
        elif np.ptp(d) <= 1e-12 * np.abs(d).max():  # every pair differs by the same amount (to rounding)
            se = 0.0
            p_worse = 0.0 if mean > 0 else 1.0
            p_better = 0.0 if mean < 0 else 1.0
        else:
            se = float(d.std(ddof=1) / np.sqrt(k))
            t = mean / se
            p_worse = float(student_t.sf(t, k - 1))
            p_better = float(student_t.cdf(t, k - 1))
        verdict = ("one seed" if k < 2 else "worse" if p_worse < alpha else "better" if p_better < alpha
                   else "within noise")
        out.append({"clip": clip, "prior": prior, "particles": n, "a": a, "b": b, "metric": metric,
                    "seeds": k, "mean_a": float(va.mean()), "mean_b": float(vb.mean()), "difference": mean, "se": se,
                    "a_better": int(np.sum(d < 0)), "p_worse": p_worse, "p_better": p_better,
                    "verdict": verdict})
    return out
