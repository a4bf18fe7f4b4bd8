"""Statistics of a set of runs: means and spreads over trials, the ordering of the priors, equal compute.

Rows are dicts with at least ``clip``, ``prior``, ``particles``, ``trial`` and
the :data:`METRICS`; they come from a sweep's run files
(:func:`artrack.experiments.sweep.read_results`) or from any other source.
"""

from __future__ import annotations

import numpy as np

from .run import PRIOR_NAMES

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
