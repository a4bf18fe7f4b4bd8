"""A mixture of motion models as a prior: every particle carries which component it moves by.

:class:`MixturePrior` is a multiple-model (mixed-state) prior, as in Isard &
Blake's mixed-state CONDENSATION (ECCV 1998) and the interacting-multiple-model
filters of target tracking: the state of particle ``i`` is its pose and a
discrete label ``k_i ∈ {1..K}``; per frame

    k_t^i = k_{t-1}^i            with probability 1 − s
          ~ uniform on the others  with probability s        (``switching``)
    θ_t^i ~ p_{k_t^i}(θ_t | θ_{t-1}^i)                        (component k's prior)

and the likelihood selects labels along with poses (labels are resampled with
their particles). The labels start spread evenly over the components; the
switching probability lets a component that was dropped come back when the
motion changes. Component priors may be second order
(:class:`~.dynamics.ConstantVelocityPrior`): their velocities are part of the
state and are carried across a switch (all components move the same root DoFs).
:class:`artrack.priors.library.mixture.MixtureLibrary` makes one from recordings.
"""

from __future__ import annotations

import numpy as np

from ...core.skeleton import Skeleton
from ...errors import ArgumentError
from ..base import check_rng, check_state, check_theta_prev

__all__ = ["MixturePrior", "SWITCHING"]

#: probability per frame (at 30 Hz) that a particle moves to another component: about once in three seconds,
#: the time scale on which a person changes what they do; a modelling choice, not fitted to any clip
SWITCHING = 0.01


class MixturePrior:
    """Per-particle choice among the priors ``components`` (same skeleton); see the module docstring.

    Parameters
    ----------
    components : list of priors (``sample(theta_prev, rng)``; optionally second order with
        ``init_state`` / ``sample_state`` — then all of them, with states of one size)
    switching : probability per frame that a particle's label changes (to a uniformly chosen other one)
    names : a label for each component (for reports)

    State: (N, S + 1) — the components' own state (S columns, 0 for first-order components), then the
    label as a float.
    """

    def __init__(self, components, switching: float = SWITCHING, names=None):
        comps = list(components)
        if not comps:
            raise ArgumentError("a mixture prior needs at least one component")
        self.components = comps
        self.skeleton = comps[0].skeleton
        if not isinstance(self.skeleton, Skeleton):
            raise TypeError(f"components must be priors with a Skeleton, got {type(self.skeleton).__name__}")
        for c in comps[1:]:
            if c.skeleton.dof_names != self.skeleton.dof_names:
                raise ArgumentError("the mixture's components must share one skeleton")
        second = [hasattr(c, "sample_state") for c in comps]
        if any(second) and not all(second):
            raise ArgumentError("the mixture's components must be all first order or all second order")
        self.inner_dim = int(getattr(comps[0], "state_dim", 0)) if all(second) else 0
        if any(int(getattr(c, "state_dim", 0)) != self.inner_dim for c in comps if hasattr(c, "sample_state")):
            raise ArgumentError("the mixture's second-order components must have states of one size")
        self.switching = float(switching)
        if not (0.0 <= self.switching <= 1.0):
            raise ArgumentError(f"switching must be a probability, got {switching!r}")
        self.names = tuple(names) if names is not None else tuple(f"component {k}" for k in range(len(comps)))
        if len(self.names) != len(comps):
            raise ArgumentError(f"names must have one entry a component ({len(comps)}), got {len(self.names)}")
        self.name = comps[0].name
        self.state_dim = self.inner_dim + 1
        self.last_info = None

    def __repr__(self):
        return f"MixturePrior({len(self.components)} × {self.name}, switching={self.switching:g})"

    @property
    def n_components(self) -> int:
        return len(self.components)

    @property
    def variances(self):
        """The components' variances stacked, (K, ·)."""
        return np.stack([np.asarray(c.variances) for c in self.components])

    def labels(self, state) -> np.ndarray:
        """(N,) int: each particle's component, from its state."""
        return np.asarray(state)[:, -1].astype(np.int64)

    def init_state(self, particles, rng: np.random.Generator) -> np.ndarray:
        """Labels spread evenly over the components (in a random order), and each component's initial state."""
        rng = check_rng(rng)
        p = np.asarray(particles, dtype=np.float64).reshape(-1, self.skeleton.n_dof)
        n, K = len(p), self.n_components
        labels = rng.permutation(np.arange(n) % K)
        state = np.zeros((n, self.state_dim))
        state[:, -1] = labels
        if self.inner_dim:
            for k in range(K):
                idx = np.flatnonzero(labels == k)
                if idx.size:
                    state[idx, :-1] = self.components[k].init_state(p[idx], rng)
        return state

    def _switch(self, labels, rng) -> np.ndarray:
        K = self.n_components
        if K == 1 or self.switching == 0:
            return labels
        flip = rng.random(len(labels)) < self.switching
        other = (labels + rng.integers(1, K, len(labels))) % K  # uniform over the K - 1 others
        return np.where(flip, other, labels)

    def sample_state(self, theta_prev, state, rng: np.random.Generator):
        """One step: ``(theta_prev (N, D), state (N, S + 1)) -> (theta (N, D), state)``."""
        rng = check_rng(rng)
        th, single = check_theta_prev(self.skeleton, theta_prev)
        st = check_state(state, len(th), self.state_dim)
        labels = self._switch(self.labels(st), rng)
        out_theta = np.empty_like(th)
        out_state = np.empty_like(st)
        out_state[:, -1] = labels
        for k in np.unique(labels):
            idx = np.flatnonzero(labels == k)
            comp = self.components[k]
            if self.inner_dim:
                t, s = comp.sample_state(th[idx], st[idx, :-1], rng)
                out_state[idx, :-1] = s
            else:
                t = comp.sample(th[idx], rng)
            out_theta[idx] = t
        return (out_theta[0], out_state[0]) if single else (out_theta, out_state)

    def sample(self, theta_prev, rng: np.random.Generator, return_info: bool = False):
        """The first-order interface: each particle moves by a component drawn at random (no state kept)."""
        rng = check_rng(rng)
        th, single = check_theta_prev(self.skeleton, theta_prev)
        labels = rng.integers(0, self.n_components, len(th))
        out = np.empty_like(th)
        for k in np.unique(labels):
            idx = np.flatnonzero(labels == k)
            out[idx] = self.components[k].sample(th[idx], rng)
        out = out[0] if single else out
        return (out, None) if return_info else out

    @property
    def state_dofs(self) -> np.ndarray:
        """The components' state columns (they share one layout), then -1 for the label."""
        inner = getattr(self.components[0], "state_dofs", None) if self.inner_dim else None
        head = np.zeros(0, np.int64) if inner is None else np.asarray(inner, np.int64)
        return np.r_[head, [-1]].astype(np.int64)

    def diffuse(self, theta, state, scale, rng):
        """Each particle diffused by its own component; the labels are kept."""
        from ..diffusion import diffuse

        th, _ = check_theta_prev(self.skeleton, theta, "theta")
        rng = check_rng(rng)
        st = np.array(state, dtype=np.float64, copy=True)
        labels = self.labels(st)
        out = np.empty_like(th)
        for k in np.unique(labels):
            idx = np.flatnonzero(labels == k)
            comp = self.components[k]
            if self.inner_dim:
                out[idx], st[idx, :-1] = diffuse(comp, th[idx], st[idx, :-1], scale, rng)
            else:
                out[idx] = diffuse(comp, th[idx], None, scale, rng)[0]
        return out, st
