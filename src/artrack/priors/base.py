"""What every motion prior offers: p(θ_t | θ_{t-1}) to sample from, and how it is checked.

The particle filter sees a prior only through :class:`Prior`, and never tests
its type: ``sample`` moves N particles one frame; ``init_state`` /
``sample_state`` carry a per-particle state (a velocity, per-limb factors, a
regime label) when ``state_dim`` > 0; ``diffuse`` moves the particles by the
prior's own noise at a smaller scale (the annealed layers); ``state_dofs`` says
which DoF each state column moves with (-1: the particle as a whole).
:class:`FirstOrderPrior` gives a first-order prior with a noise ``std`` all of
that but ``sample``. The three priors of the paper live in
:mod:`.angular`, :mod:`.projected` and :mod:`.tangent`; each learns its
diagonal variances from ground truth with ``from_motion`` (see
:mod:`.learning`).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from ..core.skeleton import Skeleton
from ..errors import ArgumentError

__all__ = ["Prior", "FirstOrderPrior", "scaled", "check_rng", "check_skeleton", "check_theta_prev", "check_variances"]


@runtime_checkable
class Prior(Protocol):
    """p(θ_t | θ_{t-1}) on a skeleton.

    ``sample(theta_prev (N, D), rng) -> theta (N, D)``: one draw per particle,
    every draw within ``skeleton.lower``/``upper``.
    """

    name: str
    skeleton: Skeleton
    #: columns of the per-particle state (0: a first-order prior, the paper's)
    state_dim: int
    #: (state_dim,) the DoF each state column moves with (-1: none), or None without state
    state_dofs: np.ndarray | None

    def sample(self, theta_prev: np.ndarray, rng: np.random.Generator, return_info: bool = False):
        """(N, D) draws of θ_t given θ_{t-1} (a first-order prior; a second-order one uses ``sample_state``)."""

    def init_state(self, particles: np.ndarray, rng: np.random.Generator):
        """(N, state_dim) the state of N particles at the start, or None for a first-order prior."""

    def diffuse(self, theta: np.ndarray, state, scale, rng: np.random.Generator):
        """``(theta, state)``: every particle moved by the prior's noise at ``scale`` (no drift), within the
        joint limits; the state (velocities) moved with it."""


def scaled(prior, scale):
    """A shallow copy of a first-order prior with ``std`` × ``scale`` (the prior's draw at that scale)."""
    import copy

    if not hasattr(prior, "std") or getattr(prior, "state_dim", 0):
        raise ArgumentError(f"{type(prior).__name__} has no noise scale (a first-order prior with a std)")
    s = np.asarray(scale, dtype=np.float64)
    if not (np.all(np.isfinite(s)) and np.all(s > 0)):
        raise ArgumentError(f"the diffusion scale must be finite and > 0, got {scale!r}")
    b = copy.copy(prior)
    b.std = np.asarray(prior.std) * s
    return b


class WrapsBasePrior:
    """The first-order interface of a prior with per-particle state around a first-order ``base`` prior
    (:class:`~.state.dynamics.ConstantVelocityPrior`, :class:`~.state.limbscale.LimbScalePrior`): called
    without its state, it is the base prior's own draw (zero velocity, every factor 1; no state kept)."""

    def sample(self, theta_prev, rng: np.random.Generator, return_info: bool = False):
        out = self.base.sample(theta_prev, rng)
        self.last_info = getattr(self.base, "last_info", None)
        return (out, self.last_info) if return_info else out


class FirstOrderPrior:
    """The state-free half of the protocol for a first-order prior that draws its noise as
    ``std * standard_normal`` (the angular, projected, tangent and Brownian priors): no state, and the
    diffusion at scale s is the prior's own draw with ``std`` × s, centred on the particle (a scalar s, or an
    array broadcasting against ``std``: (K,) per variance, (N, K) per particle)."""

    state_dim = 0
    state_dofs = None

    def init_state(self, particles, rng):
        return None

    def diffuse(self, theta, state, scale, rng):
        th, _ = check_theta_prev(self.skeleton, theta, "theta")
        return np.asarray(scaled(self, scale).sample(th, check_rng(rng)), dtype=np.float64), state


def check_rng(rng) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator (numpy.random.default_rng(seed)), "
                         f"got {type(rng).__name__}")
    return rng


def check_state(state, n: int, dim: int, name: str = "state") -> np.ndarray:
    """A second-order prior's per-particle state as (n, dim) float64, or :class:`ArgumentError`."""
    st = np.asarray(state, dtype=np.float64)
    if st.size != n * dim or (st.ndim == 2 and st.shape != (n, dim)):
        raise ArgumentError(f"{name} must have shape ({n}, {dim}), got {np.shape(state)}")
    return st.reshape(n, dim)


def check_skeleton(skeleton) -> Skeleton:
    if not isinstance(skeleton, Skeleton):
        raise TypeError(f"skeleton must be a Skeleton, got {type(skeleton).__name__}")
    return skeleton


def check_theta_prev(skeleton: Skeleton, theta_prev, name: str = "theta_prev") -> tuple[np.ndarray, bool]:
    """(N, D) float64 copy of the previous poses, and whether a single (D,) pose was given.

    Raises ValueError for a wrong shape, non-finite values or poses outside the joint limits.
    """
    th, single = skeleton.check_theta(theta_prev, name)
    inside = skeleton.within_limits(th, atol=1e-9)
    if not np.all(inside):
        k = int(np.flatnonzero(~inside)[0])
        bad = [skeleton.dof_names[i] for i in np.flatnonzero((th[k] < skeleton.lower - 1e-9)
                                                            | (th[k] > skeleton.upper + 1e-9))]
        raise ArgumentError(f"{name}[{k}] is outside the joint limits at {bad}")
    return np.clip(th, skeleton.lower, skeleton.upper), single


def check_variances(variances, size: int, name: str = "variances") -> np.ndarray:
    """(size,) positive finite variances as a read-only float64 array."""
    v = np.array(variances, dtype=np.float64, copy=True)
    if v.ndim == 0:
        v = np.full(size, float(v))
    if v.shape != (size,):
        raise ArgumentError(f"{name} must have shape ({size},), got {v.shape}")
    if not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise ArgumentError(f"{name} must be positive and finite")
    v.setflags(write=False)
    return v
