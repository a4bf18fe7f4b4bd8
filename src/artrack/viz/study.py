"""The study's figure: each spatial prior's gain over the angular prior, with its 95 % interval, by regime.

One panel a particle count; bars grouped by sweep (pipeline and regime), one bar a
spatial prior: the paired gain (one minus the geometric mean of E_prior / E_angular) in percent with its
clustered-bootstrap interval (:mod:`artrack.experiments.verdicts`) — the same
numbers as the study's ``verdicts.json`` and "When do the spatial priors help?".
Above zero the spatial prior's error is lower; a bar whose interval crosses zero
is no detectable difference.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from .sweep import PRIOR_STYLE, _save
from ._text import figure_text

__all__ = ["study_figure", "write_study_figure"]


def study_figure(verdict_rows: list, path, title: str | None = None) -> Path:
    """``verdict_rows``: :func:`artrack.experiments.verdicts.prior_verdicts` rows (the error's are drawn)."""
    rows = [r for r in verdict_rows if r["metric"] == "error_m"]
    groups = list(dict.fromkeys((r["pipeline"], r["ablate"], r["regime"]) for r in rows))
    counts = sorted({r["particles"] for r in rows})
    priors = [p for p in PRIOR_STYLE if p != "angular" and any(r["prior"] == p for r in rows)]
    fig = Figure(figsize=(max(6.0, 0.7 * len(groups) * max(len(counts), 1)), 4.6))
    axes = fig.subplots(1, max(len(counts), 1), squeeze=False)[0]
    width = 0.8 / max(len(priors), 1)
    x = np.arange(len(groups))
    cell = {(r["pipeline"], r["ablate"], r["regime"], r["particles"], r["prior"]): r for r in rows}
    for ax, n in zip(axes, counts):
        for i, p in enumerate(priors):
            got = [cell.get(g + (n, p)) for g in groups]
            val = np.array([100 * r["gain"] if r else np.nan for r in got])
            lo = np.array([100 * r["ci_low"] if r else np.nan for r in got])
            hi = np.array([100 * r["ci_high"] if r else np.nan for r in got])
            err = np.vstack([np.nan_to_num(val - lo), np.nan_to_num(hi - val)])
            st = PRIOR_STYLE[p]
            ax.bar(x + (i - (len(priors) - 1) / 2) * width, val, width, yerr=err, capsize=2, color=st["color"],
                   label=st["label"])
        ax.set_xticks(x)
        ax.set_xticklabels([f"{'no ' + a if a else pl} {rg}" for pl, a, rg in groups], rotation=40, ha="right",
                           fontsize=7)
        ax.axhline(0.0, color="black", linewidth=0.8)
        ax.set_ylabel("Gain over the angular prior (%), 95 % CI")
        ax.set_title(f"N = {n}")
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle(figure_text(title, None) if title else
                 "Fair comparison: lower error than the angular prior (> 0) or higher (< 0)")
    fig.tight_layout()
    return _save(fig, path)


def write_study_figure(specs: dict, out) -> Path | None:
    """``out/study.png`` from the sweeps' run files (None while no sweep has paired runs)."""
    from ..experiments.study import study_rows
    from ..experiments.verdicts import prior_verdicts

    rows = prior_verdicts(study_rows(specs, out), seed=next(iter(specs.values())).seed, metrics=("error_m",))
    if not rows:
        return None
    return study_figure(rows, Path(out) / "study.png")
