"""Fig. 2: samples of the three priors drawn from one pose, as 3-D skeletons.

:func:`draw_samples` draws n poses from each prior at θ_{t-1}; :func:`sample_spread`
measures, per end-effector, the root-mean-square distance of the samples from
their mean (metres), chain by chain from the root outward; :func:`plot_samples`
draws them as thin skeletons over the thick mean pose, one panel a prior, all
panels with the same viewpoint and scale.
"""

from __future__ import annotations

import numpy as np

from ..core.kinematics import forward_kinematics
from ..core.skeleton import Skeleton
from ..errors import ArgumentError
from ..io._files import atomic_path
from ..io.outputs import figure_metadata
from ._text import figure_text

__all__ = ["draw_samples", "sample_spread", "chain_spreads", "plot_samples", "hand_spread"]

_HANDS = ("l_wrist", "r_wrist")


def draw_samples(priors: dict, theta_prev, n: int, rng: np.random.Generator) -> dict:
    """``{name: (n, D) samples}``: n draws of every prior from the single pose ``theta_prev`` (D,)."""
    if int(n) < 1:
        raise ArgumentError(f"n must be >= 1, got {n}")
    th = np.asarray(theta_prev, dtype=np.float64)
    if th.ndim != 1:
        raise ArgumentError(f"theta_prev must be one pose (D,), got shape {th.shape}")
    return {name: p.sample(np.repeat(th[None], int(n), axis=0), rng) for name, p in priors.items()}


def sample_spread(skeleton: Skeleton, samples) -> np.ndarray:
    """(L,) RMS distance of every end-effector's sample positions from their mean, metres."""
    P = forward_kinematics(skeleton, np.atleast_2d(samples))[:, skeleton.end_effectors]
    return np.sqrt(np.mean(np.sum((P - P.mean(axis=0)) ** 2, axis=-1), axis=0))


def _chain_names(skeleton: Skeleton) -> dict:
    """Chains from the root outward as end-effector names, named by limb where the leaf is known."""
    from ..core.humans import LIMB_GROUPS

    by_leaf = {pts[-1]: limb for limb, pts in LIMB_GROUPS.items()}
    ee = set(skeleton.end_effectors.tolist())
    out = {}
    for leaf, path in skeleton.chains().items():
        out[by_leaf.get(leaf, leaf)] = [skeleton.joint_names[j] for j in path if j in ee]
    return out


def chain_spreads(skeleton: Skeleton, samples) -> dict:
    """``{"chains": {chain: [{"name", "std_m"}, ...]}}`` from the root outward (the JSON of Fig. 2)."""
    spread = dict(zip(skeleton.end_effector_names, sample_spread(skeleton, samples)))
    return {"chains": {c: [{"name": n, "std_m": float(spread[n])} for n in names]
                       for c, names in _chain_names(skeleton).items()}}


def hand_spread(skeleton: Skeleton, samples) -> float:
    """Mean of the two hands' (wrists') sample spreads, metres (the quantity Fig. 2 compares)."""
    spread = dict(zip(skeleton.end_effector_names, sample_spread(skeleton, samples)))
    hands = [spread[h] for h in _HANDS if h in spread]
    if not hands:
        raise ArgumentError(f"skeleton {skeleton.name!r} has no end-effectors named {_HANDS}")
    return float(np.mean(hands))


def plot_samples(skeleton: Skeleton, theta_mean, samples: dict, path=None, title: str | None = None):
    """One 3-D panel per prior: the samples' skeletons (thin) over the pose ``theta_mean`` (thick).

    ``samples``: ``{name: (n, D)}``. All panels share viewpoint and axis limits. Saves to ``path``
    when given; returns the figure.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    mean_pos = forward_kinematics(skeleton, np.asarray(theta_mean, dtype=np.float64))
    pos = {k: forward_kinematics(skeleton, np.atleast_2d(v)) for k, v in samples.items()}
    everything = np.concatenate([mean_pos[None]] + list(pos.values())).reshape(-1, 3)
    centre = 0.5 * (everything.max(axis=0) + everything.min(axis=0))
    half = 0.5 * float(np.max(everything.max(axis=0) - everything.min(axis=0))) + 0.05
    parents = skeleton.parents
    fig = plt.figure(figsize=(4.2 * len(samples), 5.0))
    for k, (name, P) in enumerate(pos.items()):
        ax = fig.add_subplot(1, len(samples), k + 1, projection="3d")
        # data Y is up: plot (x, z, y) so matplotlib's vertical axis is the person's up
        for s in P:
            for j in range(1, len(parents)):
                a, b = s[parents[j]], s[j]
                ax.plot([a[0], b[0]], [a[2], b[2]], [a[1], b[1]], color="tab:blue", alpha=0.25, lw=0.7)
        for j in range(1, len(parents)):
            a, b = mean_pos[parents[j]], mean_pos[j]
            ax.plot([a[0], b[0]], [a[2], b[2]], [a[1], b[1]], color="black", lw=2.5)
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[2] - half, centre[2] + half)
        ax.set_zlim(centre[1] - half, centre[1] + half)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=15, azim=-70)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)")
        ax.set_zlabel("y (m)")
        ax.set_title(f"{name} prior ({len(P)} samples)")
    if title:
        fig.suptitle(figure_text(title, None))  # the caller's title holds the clip's name
    fig.tight_layout()
    if path is not None:
        with atomic_path(path) as tmp:  # whole or not at all
            fig.savefig(tmp, dpi=110, metadata=figure_metadata(path))
        plt.close(fig)
    return fig
