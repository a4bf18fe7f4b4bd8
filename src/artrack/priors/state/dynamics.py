"""Second-order ("constant-velocity") motion: any prior plus a damped, per-particle velocity of some DoFs.

The paper's priors are zero-mean random walks, p(θ_t | θ_{t-1}): a person who
walks 1.2 m/s moves 4 cm a frame at 30 Hz, always in the same direction, and a
random walk whose spread is a few millimetres falls behind within a second.
:class:`ConstantVelocityPrior` wraps any prior and gives a chosen set of DoFs
``C`` (the root's position and heading, :func:`root_dofs`) an autoregressive
second-order model, per particle::

    θ'_{t-1} = clip(θ_{t-1} + ρ ⊙ v_{t-1})           on the DoFs C, ρ (|C|,) in [0, 1]
    θ_t      ~ p_base(θ_t | θ'_{t-1})                 the wrapped prior, centred on the prediction
    v_t      = θ_t[C] − θ_{t-1}[C]                    the displacement the particle just made

The velocity is part of each particle's state, not the
displacement it happened to make: a particle whose limbs' noise pulled its
root sideways does not keep drifting that way. Per step

    v_t      = ρ ⊙ v_{t-1} + a,  a ~ N(0, diag(noise))   (the velocity's own noise, "acceleration")
    θ'_{t-1} = clip(θ_{t-1} + v_t)                       on the DoFs C
    θ_t      ~ p_base(θ_t | θ'_{t-1})                     the wrapped prior, centred on the prediction

a local-linear-trend model per DoF whose damping ρ, velocity noise and the
base prior's noise on ``C`` are learned from recordings (:mod:`.library`: ρ by
least squares on consecutive first differences, the two noises from the
variance and lag-1 autocovariance of the residual Δ_t − ρ Δ_{t-1}).
Resampling selects velocities along with poses: the particles that moved
the right way survive and keep moving.

State. The particles now carry velocities (N, |C|), per-frame units (radians
or metres a frame). The filter asks the prior for them through
:meth:`init_state` (velocities drawn from their learned stationary spread, so
a subject already walking at the first frame is caught) and moves them with
:meth:`sample_state`; it resamples them with their particles (see
:class:`artrack.filter.Tracker`). :meth:`sample` alone (the first-order
interface) predicts with zero velocity.
"""

from __future__ import annotations

import numpy as np

from ...core.humans import LIMB_GROUPS
from ...core.skeleton import Skeleton
from ..base import WrapsBasePrior, check_rng, check_state, check_theta_prev
from ...errors import ArgumentError

__all__ = ["ConstantVelocityPrior", "DYNAMICS", "root_dofs", "velocity_scope_dofs", "velocity_step"]

#: the dynamics a library prior can have
DYNAMICS = ("random-walk", "constant-velocity")


#: whether the root's heading carries a velocity too (see :func:`root_dofs`)
HEADING_VELOCITY = True


def root_dofs(skeleton, up=(0.0, 1.0, 0.0), heading: bool | None = None) -> np.ndarray:
    """Indices of the root's position DoFs and of its heading (the root rotation about the ``up`` axis).

    The root's tilts (about the horizontal axes) oscillate with the gait rather than persist, so they
    keep the base prior's random walk.
    """
    root = int(np.flatnonzero(np.asarray(skeleton.parents) < 0)[0])
    from ...core.skeleton import TRANSLATION

    kind = np.asarray(skeleton.dof_kind)
    axis = np.asarray(skeleton.dof_axis, dtype=float)
    on_root = np.asarray(skeleton.dof_joint) == root
    about_up = np.abs(axis @ np.asarray(up, float)) > 0.999
    if not (HEADING_VELOCITY if heading is None else heading):
        about_up[:] = False
    return np.flatnonzero(on_root & ((kind == TRANSLATION) | about_up))


class ConstantVelocityPrior(WrapsBasePrior):
    """A prior with a damped per-particle velocity on the DoFs ``dofs``.

    Parameters
    ----------
    base : any prior with ``skeleton`` and ``sample(theta_prev, rng)`` (its noise is the model's ε)
    dofs : (|C|,) DoF indices that carry a velocity
    damping : (|C|,) ρ in [0, 1] per frame (1: constant velocity; 0: the base random walk)
    spread : (|C|,) standard deviation of the initial velocities, per frame (radians or metres)
    noise : (|C|,) standard deviation of the velocity's change per frame (0: a constant velocity)
    """

    def __init__(self, base, dofs, damping, spread, noise=0.0):
        self.base = base
        self.skeleton = base.skeleton
        self.name = base.name
        self.dofs = np.asarray(dofs, dtype=np.int64).reshape(-1)
        D = self.skeleton.n_dof
        if self.dofs.size == 0 or self.dofs.min() < 0 or self.dofs.max() >= D or \
                len(set(self.dofs.tolist())) != self.dofs.size:
            raise ArgumentError(f"dofs must be distinct DoF indices in [0, {D}), got {self.dofs.tolist()}")
        self.damping = np.broadcast_to(np.asarray(damping, dtype=np.float64), self.dofs.shape).copy()
        self.spread = np.broadcast_to(np.asarray(spread, dtype=np.float64), self.dofs.shape).copy()
        if not (np.all(np.isfinite(self.damping)) and np.all((self.damping >= 0) & (self.damping <= 1))):
            raise ArgumentError(f"damping must lie in [0, 1], got {self.damping.tolist()}")
        self.noise = np.broadcast_to(np.asarray(noise, dtype=np.float64), self.dofs.shape).copy()
        for key in ("spread", "noise"):
            v = getattr(self, key)
            if not (np.all(np.isfinite(v)) and np.all(v >= 0)):
                raise ArgumentError(f"{key} must be finite and >= 0, got {v.tolist()}")
        self.state_dim = int(self.dofs.size)
        self.last_info = None

    def __repr__(self):
        names = [self.skeleton.dof_names[i] for i in self.dofs]
        return f"ConstantVelocityPrior({self.base!r}, dofs={names})"

    @property
    def variances(self):
        return self.base.variances

    def init_state(self, particles, rng: np.random.Generator) -> np.ndarray:
        """Initial velocities (N, |C|) for ``particles`` (N, D): N(0, spread²) per DoF."""
        rng = check_rng(rng)
        n = np.asarray(particles).reshape(-1, self.skeleton.n_dof).shape[0]
        return rng.standard_normal((n, self.state_dim)) * self.spread

    def predict_mean(self, theta_prev, velocity) -> np.ndarray:
        """θ_{t-1} + v on the DoFs C, clipped to the limits: (N, D)."""
        th = np.array(theta_prev, dtype=np.float64, copy=True)
        th[:, self.dofs] += velocity
        return self.skeleton.clip(th)

    def sample_state(self, theta_prev, velocity, rng: np.random.Generator):
        """One step of every particle: ``(theta_prev (N, D), velocity (N, |C|)) -> (theta (N, D), velocity)``."""
        rng = check_rng(rng)
        th, single = check_theta_prev(self.skeleton, theta_prev)
        v = check_state(velocity, len(th), self.state_dim, "velocity")
        v = self.damping * v + self.noise * rng.standard_normal(v.shape)
        theta = np.asarray(self.base.sample(self.predict_mean(th, v), rng), dtype=np.float64)
        self.last_info = getattr(self.base, "last_info", None)
        return (theta[0], v[0]) if single else (theta, v)

    @property
    def state_dofs(self) -> np.ndarray:
        """The DoF of each velocity column."""
        return self.dofs

    def diffuse(self, theta, state, scale, rng):
        """The velocity takes a step of its own noise at ``scale``, ``v' = v + s · noise · ε``; the pose's
        velocity DoFs move by the same ``v' − v`` (a changed velocity changes where the particle is this
        frame, as a full step would), then the base prior's noise at ``scale``."""
        th, _ = check_theta_prev(self.skeleton, theta, "theta")
        centre, v = velocity_step(self, th, np.asarray(state, dtype=np.float64), self.noise, scale, check_rng(rng))
        from ..diffusion import diffuse

        return diffuse(self.base, centre, None, scale, rng)[0], v


def velocity_scope_dofs(model: Skeleton, scope: str) -> np.ndarray:
    """Indices of the DoFs that carry a velocity in a library learned with ``velocity=scope``."""
    if scope == "root":
        return root_dofs(model)
    if scope == "all":
        return np.arange(model.n_dof)
    legs = set(LIMB_GROUPS["left_leg"]) | set(LIMB_GROUPS["right_leg"])
    leg = np.array([i for i, n in enumerate(model.dof_names) if n.rsplit(".", 1)[0] in legs], dtype=np.int64)
    return np.union1d(root_dofs(model), leg).astype(np.int64)


def velocity_step(vm, theta, v, noise, scale, rng):
    """``(centre (N, D), v')`` after a velocity step of ``noise`` (N or 1, |C|) × ``scale`` about ``v``: the
    velocity model ``vm``'s DoFs move by ``v' − v`` (clipped to the joint limits)."""
    v2 = v + scale * noise * rng.standard_normal(v.shape)
    th = np.array(theta, dtype=np.float64, copy=True)
    th[:, vm.dofs] += v2 - v
    return vm.skeleton.clip(th), v2
