"""The study's figure: how much each spatial prior lowers the error against the angular prior, by regime.

Bars grouped by regime, one bar a spatial prior, one panel a particle count: the
gain (E_angular − E_prior) / E_angular in percent, averaged over the clips (each
clip counts once, whatever the size of its error; each scored by the fair
protocol). Above zero the spatial prior helps, below it hurts — the same numbers
as the study's "When do the spatial priors help?".
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..tracking.config import PRIOR_NAMES
from .sweep import PRIOR_STYLE, _save
from ._text import figure_text

__all__ = ["study_figure", "write_study_figure"]


def study_figure(summary: dict, path, title: str | None = None) -> Path:
    """``summary``: ``{regime: {clip: {prior: {particles: {metric: (mean, sd, n)}}}}}``."""
    regimes = list(summary)
    counts = sorted({n for sr in summary.values() for sc in sr.values() for p in sc for n in sc[p]})
    priors = [p for p in PRIOR_NAMES if p != "angular"
              and any(p in sc for sr in summary.values() for sc in sr.values())]
    fig = Figure(figsize=(max(6.0, 1.3 * len(regimes) * max(len(counts), 1)), 4.2))
    axes = fig.subplots(1, max(len(counts), 1), squeeze=False)[0]
    width = 0.8 / max(len(priors), 1)
    x = np.arange(len(regimes))
    for ax, n in zip(axes, counts):
        for i, p in enumerate(priors):
            vals = []
            for r in regimes:
                v = [1.0 - sc[p][n]["error_m"][0] / sc["angular"][n]["error_m"][0] for sc in summary[r].values()
                     if p in sc and n in sc[p] and "angular" in sc and n in sc["angular"]]
                vals.append(100.0 * float(np.mean(v)) if v else np.nan)
            st = PRIOR_STYLE[p]
            ax.bar(x + (i - (len(priors) - 1) / 2) * width, vals, width, color=st["color"], label=st["label"])
        ax.set_xticks(x)
        ax.set_xticklabels(regimes, rotation=30, ha="right")
        ax.axhline(0.0, color="black", linewidth=0.8)
        ax.set_ylabel("Gain over the angular prior (%), mean over clips")
        ax.set_title(f"N = {n}")
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle(figure_text(title, None) if title else
                 "Fair comparison by regime: lower error than the angular prior (> 0) or higher (< 0)")
    fig.tight_layout()
    return _save(fig, path)


def write_study_figure(specs: dict, out) -> Path | None:
    """``out/study.png`` from the regimes' run files (None while no regime has runs)."""
    from ..experiments.study import study_summary

    summary = study_summary(specs, out)
    if not summary:
        return None
    return study_figure(summary, Path(out) / "study.png")
