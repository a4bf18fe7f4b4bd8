"""Learning while tracking: a library prior whose spread adapts to the subject, from the filter's own estimates.

A library pooled over many recordings (:mod:`.library`) must let every body
part move as much as it does in ANY of them; on a person who only waves one
hand, the other hand, the legs and the torso shake as much as in a kick or a
bow, and with 28 DoFs and a few hundred particles that breadth costs 3–5× in
tracking error (issue 11's leave-one-clip-out table). What the subject does is
not known in advance, but the filter sees it: the frame-to-frame change of its
own estimate θ̂_t tells how much each body part is moving now.

:class:`AdaptivePrior` wraps a prior (first order, or second order as
:class:`~.dynamics.ConstantVelocityPrior`) and rescales its variances every
frame by a per-group factor learned online (no ground truth). Groups are the
DoFs for the angular prior and the end-effectors for the spatial priors
(projected, tangent, Brownian: one factor for a point's three coordinates).
For group g with the library's expected second moment v0_g of the one-frame
change (the raw statistic the library learned, before calibration) the filter
observes d_t = the change of its estimate, and

    S_t = λ S_{t-1} + ‖d_{t,g}‖²,    n_t = λ n_{t-1} + 1,          λ = 1 − 1/W   (forgetting)
    v_t = (ν0 v0_g + S_t) / (ν0 + n_t)                                   (posterior mean)
    ratio_g = clip(v_t / v0_g, FLOOR, CEILING)

which is the posterior mean of a variance under a conjugate inverse-gamma
prior with ν0 pseudo-observations at the library's value (the scaled-inverse-χ²
update), with old frames down-weighted over a window of W frames so that a
person who changes what they do is followed. The prior's own (calibrated)
variances are multiplied by ratio_g: the calibration still corrects how the
prior's structure maps variances to spread (:mod:`.calibration`), and the
adaptation corrects how much this subject moves.

The observation. The estimate is the mean of the particles the prior is asked
to move: with resampling every frame (the filter's default, the paper's) they
are equally weighted, and their mean is the filter's weighted-mean estimate up
to resampling noise. d_t = (θ̂_{t-1} − θ̂_{t-1-k}) / k, the change over k =
:data:`LAG` / frame time frames per frame (rotations wrapped); for the spatial
priors the change of the end-effectors (F(θ̂_{t-1}) − F(θ̂')) / k, with θ̂' the
older estimate. For a second-order prior the DoFs that carry a velocity (the
root's position and heading) are excluded: θ̂' takes them from the newer
estimate (as the library's constant-velocity statistics take the root's
predicted motion out), and their angular factors stay 1.

Jitter and collapse. The estimate's change contains the filter's own jitter as
well as the motion. Jitter that is independent from frame to frame enters
‖d_t‖² divided by k², while a limb's smooth motion keeps its per-frame speed
over k frames: the lag is what lets a still limb's factor fall (with k = 1 it
stayed at 0.3–0.9 of the library on a person waving one hand). ``FLOOR``
keeps any factor from shrinking below 1/16 (a quarter of the library's std),
so a body part that was still can start moving again and be followed, and
``CEILING`` (×4, twice the std) stops a jitter feedback from widening the
prior without bound. Measured (issue 11's note) it learns the still limbs but
under-estimates a moving one that the filter already lags, so it is an
option (``PriorLibrary.make_prior(..., adaptive=True)``), not the default.

State. The statistics (S, n, the last estimate) belong to the prior, not to a
particle: they are reset by :meth:`AdaptivePrior.init_state`, which the filter
calls when it starts (:class:`~artrack.filter.Tracker`), and the per-particle
state is the wrapped prior's (none for a first-order one: shape (N, 0)).
"""

from __future__ import annotations

import numpy as np

from ...core.kinematics import end_effector_positions
from ...core.skeleton import TRANSLATION
from ...errors import ArgumentError
from ..base import check_rng, check_state, check_theta_prev

__all__ = ["AdaptivePrior", "PSEUDO_COUNT", "WINDOW", "LAG", "FLOOR", "CEILING", "adaptation_groups"]

#: seconds of pseudo-observations at the library's value (ν0 = PSEUDO_COUNT / frame time): how much the
#: library counts against what the filter sees; after ~one third of a second the subject's own motion counts
#: as much as the library
PSEUDO_COUNT = 1.0 / 3.0
#: seconds of the forgetting window (W = WINDOW / frame time): the time scale on which a person changes what
#: they do (the mixture's switching time, :data:`~.mixture.SWITCHING`)
WINDOW = 3.0
#: seconds between the two estimates whose change is observed (k = LAG / frame time frames, the change
#: divided by k): the filter's jitter, independent from frame to frame, enters the squared change divided
#: by k², while a limb's smooth motion over 0.13 s (a quarter of a wave's cycle) keeps its per-frame speed
LAG = 4.0 / 30.0
#: bounds on the variance factor: std between a quarter and twice the library's
FLOOR = 1.0 / 16.0
CEILING = 4.0


def adaptation_groups(prior) -> np.ndarray:
    """(len(variances),) group of every variance: the DoF (angular) or the end-effector (spatial priors)."""
    n = np.asarray(prior.variances).size
    sk = prior.skeleton
    if n == sk.n_dof:
        return np.arange(n)
    if n == 3 * sk.n_end_effectors:
        return np.repeat(np.arange(sk.n_end_effectors), 3)
    raise ArgumentError(f"cannot adapt a prior with {n} variances on a skeleton with {sk.n_dof} DoFs and "
                        f"{sk.n_end_effectors} end-effectors")


def _with_variances(prior, variances):
    """A copy of the first-order ``prior`` with other variances (same class, same settings)."""
    if hasattr(prior, "_replace"):
        return prior._replace(variances)
    return type(prior)(prior.skeleton, variances)


class AdaptivePrior:
    """A prior whose variances follow the subject's motion, learned from the filter's estimates.

    Parameters
    ----------
    prior : a first-order prior (``variances``, ``sample``; angular, projected, tangent or Brownian)
        or a second-order one with a first-order ``base`` (:class:`~.dynamics.ConstantVelocityPrior`);
        the wrapper owns it (its ``base`` is replaced as the variances adapt)
    reference : the expected second moment of the observed one-frame change per variance, same shape
        and units as the base prior's ``variances`` (m², rad²): the library's raw statistic
    frame_time : seconds between frames (scales the window and the pseudo-count, in seconds)
    pseudo_count, window : seconds (see the module docstring)
    floor, ceiling : bounds on the variance factor
    """

    def __init__(self, prior, reference, frame_time: float, *, pseudo_count: float = PSEUDO_COUNT,
                 window: float = WINDOW, lag: float = LAG, floor: float = FLOOR, ceiling: float = CEILING):
        self.inner = prior
        self.second_order = hasattr(prior, "sample_state")
        if self.second_order and not hasattr(prior, "base"):
            raise ArgumentError("a second-order prior to adapt must wrap a first-order base prior (.base)")
        base = prior.base if self.second_order else prior
        if hasattr(base, "sample_state"):
            raise ArgumentError("cannot adapt a prior of priors (a mixture); adapt its components")
        self.base0 = base
        self.skeleton = base.skeleton
        self.name = base.name
        self.groups = adaptation_groups(base)
        self.n_groups = int(self.groups.max()) + 1
        ref = np.asarray(reference, dtype=np.float64)
        if ref.shape != np.shape(base.variances) or not np.all(np.isfinite(ref)) or np.any(ref <= 0):
            raise ArgumentError(f"reference must be {np.shape(base.variances)} positive finite second moments")
        self.reference_full = ref
        self.reference = np.bincount(self.groups, ref, self.n_groups)
        for key, v in (("frame_time", frame_time), ("pseudo_count", pseudo_count), ("window", window)):
            if not (np.isfinite(v) and v > 0):
                raise ArgumentError(f"{key} must be a positive number of seconds, got {v!r}")
        if not (0 < floor <= 1 <= ceiling and np.isfinite(ceiling)):
            raise ArgumentError(f"floor and ceiling must satisfy 0 < floor <= 1 <= ceiling, got {floor}, {ceiling}")
        self.frame_time = float(frame_time)
        if not (np.isfinite(lag) and lag >= 0):
            raise ArgumentError(f"lag must be a number of seconds >= 0, got {lag!r}")
        self.lag = max(1, int(round(float(lag) / self.frame_time)))
        self.nu0 = float(pseudo_count) / self.frame_time
        self.forget = 1.0 - min(1.0, self.frame_time / float(window))
        self.floor, self.ceiling = float(floor), float(ceiling)
        self.settings = {"pseudo_count_s": float(pseudo_count), "window_s": float(window), "lag_frames": self.lag,
                         "floor": self.floor,
                         "ceiling": self.ceiling}
        self.fixed = np.zeros(self.skeleton.n_dof, dtype=bool)
        if self.second_order:
            self.fixed[np.asarray(prior.dofs, dtype=np.int64)] = True
        self.frozen_groups = np.zeros(self.n_groups, dtype=bool)
        if self.n_groups == self.skeleton.n_dof:  # angular: the velocity DoFs keep the library's noise
            self.frozen_groups = self.fixed.copy()
        self.state_dim = int(getattr(prior, "state_dim", 0)) if self.second_order else 0
        self.last_info = None
        self.reset()

    def __repr__(self):
        return f"AdaptivePrior({self.inner!r})"

    # ------------------------------------------------------------------ the statistics
    def reset(self) -> None:
        """Forget what was learned: back to the library's variances."""
        self.sums = np.zeros(self.n_groups)
        self.count = 0.0
        self.history = []
        self.observed = 0
        self._set_ratio(np.ones(self.n_groups))

    @property
    def variances(self) -> np.ndarray:
        """The base prior's variances now (the library's × :attr:`ratio`)."""
        return np.asarray(self._base.variances)

    def _set_ratio(self, ratio) -> None:
        self.ratio = np.where(self.frozen_groups, 1.0, ratio)
        self._base = _with_variances(self.base0, np.asarray(self.base0.variances) * self.ratio[self.groups])
        if self.second_order:
            self.inner.base = self._base
        else:
            self.inner = self._base

    def change(self, older, newer) -> np.ndarray:
        """Squared one-frame change per group between two estimates (D,): (n_groups,), see the module docstring."""
        a = np.array(older, dtype=np.float64)
        b = np.asarray(newer, dtype=np.float64)
        a[self.fixed] = b[self.fixed]
        if self.n_groups == self.skeleton.n_dof:
            d = b - a
            rot = np.asarray(self.skeleton.dof_kind) != TRANSLATION
            d[rot] = np.angle(np.exp(1j * d[rot]))
            return d * d
        F = end_effector_positions(self.skeleton, np.stack([a, b]))
        return np.sum((F[1] - F[0]) ** 2, axis=-1)

    def observe(self, estimate) -> None:
        """Take the filter's estimate (D,) of the current frame into the statistics and update the variances."""
        est = np.array(estimate, dtype=np.float64).reshape(-1)
        if est.shape != (self.skeleton.n_dof,) or not np.all(np.isfinite(est)):
            raise ArgumentError(f"estimate must be one finite pose ({self.skeleton.n_dof},), got {np.shape(estimate)}")
        self.history.append(est)
        if len(self.history) > self.lag + 1:
            self.history.pop(0)
        if len(self.history) == self.lag + 1:
            self.sums = self.forget * self.sums + self.change(self.history[0], est) / self.lag ** 2
            self.count = self.forget * self.count + 1.0
            v = (self.nu0 * self.reference + self.sums) / (self.nu0 + self.count)
            self._set_ratio(np.clip(v / self.reference, self.floor, self.ceiling))
            self.observed += 1

    @property
    def last_estimate(self):
        """The latest estimate observed (D,), or None."""
        return self.history[-1] if self.history else None

    # ------------------------------------------------------------------ the filter's interface
    def init_state(self, particles, rng: np.random.Generator) -> np.ndarray:
        """Start of a track: reset the statistics; the wrapped prior's per-particle state ((N, 0) if none)."""
        rng = check_rng(rng)
        self.reset()
        p = np.asarray(particles, dtype=np.float64).reshape(-1, self.skeleton.n_dof)
        if self.second_order:
            return self.inner.init_state(p, rng)
        return np.zeros((len(p), 0))

    def sample_state(self, theta_prev, state, rng: np.random.Generator):
        """Observe the particles' mean (the last estimate), adapt, then move every particle one frame."""
        rng = check_rng(rng)
        th, single = check_theta_prev(self.skeleton, theta_prev)
        st = check_state(state, len(th), self.state_dim)
        self.observe(th.mean(axis=0))
        if self.second_order:
            theta, st = self.inner.sample_state(th, st, rng)
        else:
            theta = self.inner.sample(th, rng)
        self.last_info = getattr(self.inner, "last_info", None)
        theta = np.asarray(theta, dtype=np.float64)
        return (theta[0], st[0]) if single else (theta, st)

    def sample(self, theta_prev, rng: np.random.Generator, return_info: bool = False):
        """The first-order interface: the wrapped prior's draw with the current variances (nothing learned)."""
        out = self.inner.sample(theta_prev, rng)
        self.last_info = getattr(self.inner, "last_info", None)
        return (out, self.last_info) if return_info else out

    @property
    def state_dofs(self):
        """The inner prior's."""
        return getattr(self.inner, "state_dofs", None)

    def diffuse(self, theta, state, scale, rng):
        """Its current (adapted) inner prior's diffusion, without observing anything."""
        from ..diffusion import diffuse

        return diffuse(self.inner, theta, state, scale, rng)
