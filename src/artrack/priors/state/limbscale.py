"""Per-particle, per-limb spread: the filter learns how much each limb of this person moves (self-organising).

A library pooled over many recordings lets every body part move as much as in
any of them (on a person who waves one hand, the still parts move far less than
the pooled library lets them, and a person who raises both hands moves them more
than the library's arms: docs/priors-library.md). Which limbs move, and how much,
is a property of the person being tracked, unknown in advance and changing over
time: :class:`LimbScalePrior` makes it part of every particle's state, as in
Kitagawa's self-organising state-space model (JASA 1998), and lets the
likelihood select it along with the pose. Particle ``i`` carries a log-factor
``s_{i,g}`` on the standard deviations of each limb GROUP ``g``
(:data:`GROUPS`: torso, left arm, right arm, legs), and per frame

    s_{t,g}^i = reflect(s_{t-1,g}^i + δ ε),  ε ~ N(0, 1)         (δ = ``drift`` · √(Δt / (1/30 s)))
    std^i     = std_library · exp(s_{t,g(k)}^i)                  (every variance k of the base prior)
    θ_t^i     ~ p_base(θ_t | θ'^i; std^i)                         (the base prior with particle i's spread)

with s reflected into [log ``low``, log ``high``] and drawn log-uniformly there at
the start. With a second-order (constant-velocity) library prior the root's
velocity is part of the state too, with one more log-factor of its own (in
[log ``velocity_low``, log ``high``]) on the velocity's noise and initial
spread: a person standing in place keeps particles whose root does not
travel, a walker those that do (the update is
:class:`~.dynamics.ConstantVelocityPrior`'s; its parameters are read from it).
Resampling keeps the particles whose spread explains the data: a still arm's
large factors scatter it and die out, a waving arm's small ones fall behind.

Leave-one-clip-out on the pooled library (:class:`PerLimbLibrary`) it tracks
the clips of a person in place and the run better, but it is worse on walk and
walk-turn-left, and a run either locks on or loses a limb: an option for the
pooled library, and the standing regime's spread (docs/priors-library.md,
"Per-limb spread and adaptive variances").
With every factor 1 (``low = high = 1``) the draw is the base prior's, bit for bit.

The base prior's sampler is used as it is, with a per-particle ``std`` (N, K)
in place of its (K,) one: every prior of :mod:`artrack.priors` draws
its noise as ``std * standard_normal``, which broadcasts.
"""

from __future__ import annotations

import copy

import numpy as np

from ...errors import ArgumentError
from ..base import WrapsBasePrior, check_rng, check_state, check_theta_prev

__all__ = ["GROUPS", "LOW", "HIGH", "DRIFT", "VELOCITY_LOW", "LimbScalePrior",
           "variance_groups"]

#: limb groups: name -> point names (end-effectors of the spatial priors; points with DoFs of the angular)
GROUPS = {
    "torso": ("pelvis", "spine", "neck", "head"),
    "left arm": ("l_shoulder", "l_elbow", "l_wrist"),
    "right arm": ("r_shoulder", "r_elbow", "r_wrist"),
    "legs": ("l_hip", "l_knee", "l_ankle", "r_hip", "r_knee", "r_ankle"),
}
#: range of the std factor: from an eighth of the library's (a limb at rest) to twice it (more than any
#: recording of the library); a modelling choice, wide on both sides, not fitted to any clip
LOW, HIGH = 1.0 / 8.0, 2.0
#: lowest factor on the root velocity's noise and spread: a root that stands still (the random walk)
VELOCITY_LOW = 1e-3
#: std of the log-factor's change per frame at 30 Hz: a factor of 2 within about a second of diffusion
DRIFT = 0.1
_REFERENCE_FRAME_TIME = 1.0 / 30.0


def variance_groups(prior, groups=GROUPS) -> np.ndarray:
    """(K,) group index of every variance of ``prior``: its end-effector's or its DoF's point's group."""
    sk = prior.skeleton
    k = np.asarray(prior.variances).size
    where = {p: i for i, names in enumerate(groups.values()) for p in names}
    if k == sk.n_dof:
        points = [n.rsplit(".", 1)[0] for n in sk.dof_names]
    elif k == 3 * sk.n_end_effectors:
        points = [n for n in sk.end_effector_names for _ in range(3)]
    else:
        raise ArgumentError(f"a prior with {k} variances is neither angular nor spatial on {sk.name!r}")
    missing = sorted({p for p in points if p not in where})
    if missing:
        raise ArgumentError(f"points {missing} of {sk.name!r} are in no limb group")
    return np.array([where[p] for p in points])


class LimbScalePrior(WrapsBasePrior):
    """A base prior whose spread each particle scales per limb, the factors selected by the filter.

    Parameters
    ----------
    base : first-order prior with ``std`` (K,) drawn as ``std * standard_normal`` (angular, projected,
        tangent, Brownian)
    velocity : optional :class:`~.dynamics.ConstantVelocityPrior` whose root velocity model (dofs,
        damping, spread, noise) to use (its own base is not used)
    frame_time : seconds between frames (scales the drift)
    low, high : range of the std factors; drift : see the module docstring; groups : limb groups

    State: (N, |C| + G + 1) — the root's velocities, the G limbs' log-factors, the velocity's log-factor
    ((N, G) for a first-order prior).
    """

    def __init__(self, base, velocity=None, frame_time: float = _REFERENCE_FRAME_TIME, *, low: float = LOW,
                 high: float = HIGH, drift: float = DRIFT, velocity_low: float = VELOCITY_LOW, groups=GROUPS):
        if hasattr(base, "sample_state") or not hasattr(base, "std"):
            raise ArgumentError("the base of a LimbScalePrior must be a first-order prior with a std")
        if not (0 < low <= high and 0 < velocity_low <= high and np.isfinite(high)):
            raise ArgumentError(f"the factors' range must satisfy 0 < low <= high, got {low}, {high}")
        if not (np.isfinite(frame_time) and frame_time > 0 and np.isfinite(drift) and drift >= 0):
            raise ArgumentError(f"frame_time must be > 0 and drift >= 0, got {frame_time!r}, {drift!r}")
        self.base = base
        self.skeleton = base.skeleton
        self.name = base.name
        self.velocity = velocity
        if velocity is not None and velocity.skeleton.dof_names != self.skeleton.dof_names:
            raise ArgumentError("the velocity model is for another skeleton")
        self.group_names = tuple(groups)
        self.groups = variance_groups(base, groups)
        self.n_groups = len(self.group_names)
        self.log_low, self.log_high = float(np.log(low)), float(np.log(high))
        self.log_vlow = float(np.log(velocity_low))
        self.drift = float(drift) * np.sqrt(frame_time / _REFERENCE_FRAME_TIME)
        self.n_velocity = 0 if velocity is None else int(velocity.state_dim)
        self.n_factors = self.n_groups + (velocity is not None)
        self.state_dim = self.n_velocity + self.n_factors
        self.lo = np.r_[np.full(self.n_groups, self.log_low), [self.log_vlow] * (velocity is not None)]
        self.last_info = None

    def __repr__(self):
        return f"LimbScalePrior({self.base!r}, groups={list(self.group_names)})"

    @property
    def variances(self):
        return self.base.variances

    def factors(self, state) -> np.ndarray:
        """(N, G) std factors of every particle's limbs (and (N, G + 1) with the velocity's), from its state."""
        return np.exp(np.asarray(state)[:, self.n_velocity:])

    def _reflect(self, s) -> np.ndarray:
        """``s`` (N, G[+1]) reflected into each factor's [lo, log high]."""
        lo, hi = self.lo, self.log_high
        span = hi - lo
        w = np.where(span > 0, 2.0 * span, 1.0)
        r = np.mod(s - lo, w)
        return np.where(span > 0, lo + np.where(r > span, w - r, r), lo)

    def init_state(self, particles, rng: np.random.Generator) -> np.ndarray:
        """Log-factors drawn log-uniformly in the range; root velocities from the model's spread × the torso's."""
        rng = check_rng(rng)
        n = np.asarray(particles).reshape(-1, self.skeleton.n_dof).shape[0]
        s = rng.uniform(self.lo, self.log_high, (n, self.n_factors))
        if self.velocity is None:
            return s
        v = rng.standard_normal((n, self.n_velocity)) * self.velocity.spread * np.exp(s[:, -1:])
        return np.concatenate([v, s], axis=1)

    def draw(self, theta, factors, rng: np.random.Generator) -> np.ndarray:
        """The base prior's draw from ``theta`` (N, D) with particle i's std × ``factors[i]`` (N, G)."""
        b = copy.copy(self.base)
        b.std = self.base.std * factors[:, self.groups]  # (the Brownian walk derives its sub-steps' from it)
        out = b.sample(theta, rng)
        self.last_info = getattr(b, "last_info", None)
        return np.asarray(out, dtype=np.float64)

    def sample_state(self, theta_prev, state, rng: np.random.Generator):
        """One frame: drift the factors, move the root's velocity, draw every particle with its spread."""
        rng = check_rng(rng)
        th, single = check_theta_prev(self.skeleton, theta_prev)
        st = check_state(state, len(th), self.state_dim).copy()
        s = self._reflect(st[:, self.n_velocity:] + self.drift * rng.standard_normal((len(th), self.n_factors)))
        st[:, self.n_velocity:] = s
        centre = th
        if self.velocity is not None:
            vm = self.velocity
            v = vm.damping * st[:, :self.n_velocity] + \
                vm.noise * np.exp(s[:, -1:]) * rng.standard_normal((len(th), self.n_velocity))
            st[:, :self.n_velocity] = v
            centre = vm.predict_mean(th, v)
        theta = self.draw(centre, np.exp(s[:, :self.n_groups]), rng)
        return (theta[0], st[0]) if single else (theta, st)

    @property
    def state_dofs(self) -> np.ndarray:
        """The velocity columns' DoFs, then -1 for each per-limb factor."""
        head = np.zeros(0, np.int64) if self.velocity is None else np.asarray(self.velocity.dofs, np.int64)
        return np.r_[head, np.full(self.n_factors, -1, np.int64)]

    def diffuse(self, theta, state, scale, rng):
        """The particle's own per-limb factors times ``scale`` (the factors do not drift within a frame), and
        the velocity's noise times the particle's velocity factor and ``scale``."""
        from .dynamics import velocity_step

        th, _ = check_theta_prev(self.skeleton, theta, "theta")
        rng = check_rng(rng)
        st = np.array(state, dtype=np.float64, copy=True)
        f = self.factors(st)
        centre = th
        if self.velocity is not None:
            nv = self.n_velocity
            centre, st[:, :nv] = velocity_step(self.velocity, th, st[:, :nv], self.velocity.noise * f[:, -1:],
                                               scale, rng)
        return self.draw(centre, scale * f[:, :self.n_groups], rng), st
