"""The sweep's figures: the paper's Fig. 4 (and Fig. 6) for one clip.

Three panels against the number of particles — (a) error E, (b) smoothness
S, (c) running time per frame — one line a prior, the mean over trials with
the standard deviation as error bars, as in Hauberg et al. (2010), Fig. 4.
A fourth figure, error against running time, shows the equal-compute
comparison the paper reads off panels (a) and (c).

Matplotlib with the Agg canvas directly (no pyplot state), so figures can be
written from any thread or process without a display.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..tracking.config import PRIOR_NAMES
from ..io._files import atomic_path
from ..io.outputs import figure_metadata
from ._text import figure_text

__all__ = ["fig4", "error_vs_time", "sensitivity_figure", "write_sweep_figures", "PRIOR_STYLE"]

# colours and markers as in the paper's legend order: angular, projected, tangent
PRIOR_STYLE = {
    "angular": {"color": "#d62728", "marker": "s", "label": "Angular"},
    "projected": {"color": "#1f77b4", "marker": "o", "label": "Projected"},
    "tangent": {"color": "#2ca02c", "marker": "^", "label": "Tangent"},
    "brownian": {"color": "#9467bd", "marker": "D", "label": "Brownian"},
}

_PANELS = (
    ("error_m", "Error E (m)", "(a) error"),
    ("smoothness_m", "Smoothness S (m)", "(b) smoothness"),
    ("seconds_per_frame", "Time per frame (s)", "(c) running time"),
)


def _save(fig: Figure, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    with atomic_path(path) as tmp:  # whole or not at all
        fig.savefig(tmp, dpi=110, metadata=figure_metadata(path))
    return path


def fig4(summary_clip: dict, path, title: str | None = None) -> Path:
    """Write the three panels of Fig. 4 for one clip.

    Parameters
    ----------
    summary_clip : ``{prior: {particles: {metric: (mean, sd, n)}}}`` — one clip
        of :func:`artrack.experiments.sweep.summarise`
    path : where to write the PNG
    title : the figure's title (e.g. the clip's name)
    """
    fig = Figure(figsize=(13, 4.0))
    axes = fig.subplots(1, 3)
    for ax, (metric, ylabel, panel) in zip(axes, _PANELS):
        for prior in [p for p in PRIOR_NAMES if p in summary_clip]:
            counts = sorted(summary_clip[prior])
            mean = [summary_clip[prior][n][metric][0] for n in counts]
            sd = [summary_clip[prior][n][metric][1] for n in counts]
            st = PRIOR_STYLE[prior]
            ax.errorbar(counts, mean, yerr=sd, color=st["color"], marker=st["marker"], label=st["label"],
                        capsize=3, linewidth=1.5, markersize=5)
        ax.set_xlabel("Number of particles")
        ax.set_ylabel(ylabel)
        ax.set_title(panel)
        ax.grid(True, alpha=0.3)
        if metric != "seconds_per_frame":
            ax.set_ylim(bottom=0)
    axes[0].legend(loc="best")
    if title:
        fig.suptitle(figure_text(title, None))  # the clip's name
    fig.tight_layout()
    return _save(fig, path)


def error_vs_time(summary_clip: dict, path, title: str | None = None) -> Path:
    """Mean error against mean time per frame (log time), one line a prior: the equal-compute view."""
    fig = Figure(figsize=(5.5, 4.2))
    ax = fig.subplots()
    for prior in [p for p in PRIOR_NAMES if p in summary_clip]:
        counts = sorted(summary_clip[prior])
        t = [summary_clip[prior][n]["seconds_per_frame"][0] for n in counts]
        e = [summary_clip[prior][n]["error_m"][0] for n in counts]
        sd = [summary_clip[prior][n]["error_m"][1] for n in counts]
        st = PRIOR_STYLE[prior]
        ax.errorbar(t, e, yerr=sd, color=st["color"], marker=st["marker"], label=st["label"], capsize=3)
        for n, x, y in zip(counts, t, e):
            ax.annotate(str(n), (x, y), textcoords="offset points", xytext=(3, 3), fontsize=7, color=st["color"])
    ax.set_xscale("log")
    ax.set_xlabel("Time per frame (s)")
    ax.set_ylabel("Error E (m)")
    ax.set_title(figure_text(title, None) if title else "Error at equal compute")
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(loc="best")
    fig.tight_layout()
    return _save(fig, path)


def sensitivity_figure(sens_clip: dict, path, calibrated: dict | None = None, title: str | None = None) -> Path:
    """E and S against the std factor, one panel a metric and particle count, one line a prior.

    ``sens_clip``: ``{prior: {particles: {factor: {metric: (mean, sd, n)}}}}`` (one clip of
    :func:`artrack.experiments.stats.sensitivity`); ``calibrated``: ``{prior: factor}`` marked by a
    dotted vertical line in the prior's colour (the fair protocol's calibrated factors; 1 for the paper's).
    """
    counts = sorted({n for by_n in sens_clip.values() for n in by_n})
    fig = Figure(figsize=(4.2 * max(len(counts), 1), 7.0))
    axes = fig.subplots(2, max(len(counts), 1), squeeze=False)
    for row, (metric, ylabel) in enumerate((("error_m", "Error E (m)"), ("smoothness_m", "Smoothness S (m)"))):
        for col, n in enumerate(counts):
            ax = axes[row][col]
            for prior in [p for p in PRIOR_NAMES if p in sens_clip and n in sens_clip[p]]:
                by_f = sens_clip[prior][n]
                fs = sorted(by_f)
                st = PRIOR_STYLE[prior]
                ax.errorbar(fs, [by_f[f][metric][0] for f in fs], yerr=[by_f[f][metric][1] for f in fs],
                            color=st["color"], marker=st["marker"], label=st["label"], capsize=3)
                if calibrated and prior in calibrated:
                    ax.axvline(calibrated[prior], color=st["color"], linestyle=":", linewidth=1.2)
            ax.set_xlabel("Std factor (× every standard deviation)")
            ax.set_ylabel(ylabel)
            ax.set_title(f"N = {n}")
            ax.set_ylim(bottom=0)
            ax.grid(True, alpha=0.3)
    axes[0][0].legend(loc="best")
    fig.suptitle((figure_text(title, None) + ": " if title else "")
                 + "sensitivity to the std factor (dotted: calibrated factor)")
    fig.tight_layout()
    return _save(fig, path)


def write_sweep_figures(spec, out) -> list[Path]:
    """``out/<clip>/fig4.png``, ``error_vs_time.png`` (and ``sensitivity.png`` with std factors) for every
    clip with finished runs."""
    from ..experiments.fair import calibrated_factor
    from ..experiments.stats import sensitivity
    from ..experiments.sweep import RunStore, read_results, summarise

    summary = summarise(read_results(spec, out))
    sens = sensitivity(read_results(spec, out, sensitivity=True)) if spec.std_factors else {}
    written = []
    for clip in spec.clip_names:
        if clip in summary:
            written.append(fig4(summary[clip], Path(out) / clip / "fig4.png", title=clip))
            written.append(error_vs_time(summary[clip], Path(out) / clip / "error_vs_time.png", title=clip))
        if clip in sens:
            lib = RunStore(out).load_training(clip) if spec.protocol == "fair" else None
            cal = ({p: calibrated_factor(lib, p) for p in sens[clip]} if lib is not None
                   else {p: 1.0 for p in sens[clip]})
            written.append(sensitivity_figure(sens[clip], Path(out) / clip / "sensitivity.png", cal, title=clip))
    return written
