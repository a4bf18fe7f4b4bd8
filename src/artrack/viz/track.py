"""Figures of a tracking run: error per frame, per limb; the demo's comparison of priors."""

from __future__ import annotations

import numpy as np

from ..io._files import atomic_path
from ..io.outputs import figure_metadata
from ._text import figure_text


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_error_curves(result, path, title: str | None = None) -> None:
    """``error.png`` of ``artrack track``: the mean error per frame and each limb's, in cm.

    The clip's name in the title is drawn literally (:func:`~artrack.viz._text.figure_text`).

    ``result`` is a :class:`artrack.tracking.run.TrackResult`.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.2), dpi=110)
    x = np.arange(1, len(result.error_per_frame) + 1)
    for limb, curve in result.per_limb_error_per_frame.items():
        ax.plot(x, 100 * curve, lw=1.0, alpha=0.8, label=limb.replace("_", " "))
    ax.plot(x, 100 * result.error_per_frame, color="black", lw=2.0, label="all end-effectors (E)")
    ax.set_xlabel("frame")
    ax.set_ylabel("distance to the recorded joints (cm)")
    m = result.metrics
    ax.set_title(figure_text(title, None) if title else
                 f"{figure_text(m['clip'])}: {figure_text(m['prior'])} prior, {m['particles']} particles — "
                 f"E = {100 * m['error_m']:.1f} cm, S = {100 * m['smoothness_m']:.2f} cm")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=3, loc="upper left")
    ax.set_ylim(bottom=0)
    try:
        fig.tight_layout()
        with atomic_path(path) as tmp:  # whole or not at all
            fig.savefig(tmp, metadata=figure_metadata(path))
    finally:
        plt.close(fig)


def plot_prior_comparison(results: dict, path, title: str = "") -> None:
    """The demo's figure: one error curve a prior (``results``: prior -> TrackResult)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.2), dpi=110)
    colors = {"angular": "tab:red", "projected": "tab:blue", "tangent": "tab:green"}
    for prior, res in results.items():
        x = np.arange(1, len(res.error_per_frame) + 1)
        m = res.metrics
        ax.plot(x, 100 * res.error_per_frame, color=colors.get(prior), lw=1.6,
                label=f"{prior}: E = {100 * m['error_m']:.1f} cm, S = {100 * m['smoothness_m']:.2f} cm, "
                      f"{m['fps']:.0f} fps")
    ax.set_xlabel("frame")
    ax.set_ylabel("error per frame (cm)")
    ax.set_title(figure_text(title, None))  # the caller's title holds the clip's name
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_ylim(bottom=0)
    fig.tight_layout()
    with atomic_path(path) as tmp:  # whole or not at all
        fig.savefig(tmp, metadata=figure_metadata(path))
    plt.close(fig)
