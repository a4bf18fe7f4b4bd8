"""The particle filter that combines a motion prior and a likelihood (paper Sec. 5).

One step, for the points ``Z_t`` of a frame::

    predict    θ_t^i ~ p(θ_t | θ_{t-1}^i)             (the prior's ``sample``)
    weigh      log w^i += log p(Z_t | θ_t^i)          (log space, log-sum-exp)
    estimate   the weighted mean of the particles
    resample   ancestors by systematic (default), stratified, residual or
               multinomial resampling — every frame, or only when the
               effective sample size (ESS) falls below ``ess_threshold · N``

With ``layers=K`` > 1 the prediction is followed by K − 1 annealed layers
(Deutscher, Blake & Reid 2000; :mod:`.annealed`): the particles are resampled
by a softened likelihood and moved again by the prior's own noise, shrunk per
layer, before the weighing above — a search within the frame for motion faster
than the prior's spread. ``layers=1`` (the default) is the filter above, bit for bit.

The estimate is, as in the paper, the weighted average of the particles'
angles, mapped through forward kinematics (``estimator="angles"``). The
alternative ``estimator="positions"`` averages the particles' point positions
instead: it is the minimum-mean-square spatial estimate, but need not lie on
the pose manifold (bone lengths shrink when particles disagree); its ``theta``
is still the angle average. Unbounded angles (the root's yaw) are averaged
arithmetically, which is right while the particles are concentrated — always
the case after the first frame of a track.

Degenerate cases, each tested:

* every log-weight −inf or NaN (no particle explains the data at all): the
  weights are reset to uniform, a :class:`DegenerateWeightsWarning` is issued
  and the frame's record has ``degenerate=True``; a NaN for only some
  particles gives those particles weight 0;
* a frame with no points carries no evidence: the particles are predicted and
  the weights are left as they were (``Estimate.log_likelihood`` is ``nan``);
* ``N = 1``: a single particle is a (noisy) prior simulation; ESS is 1.

The filter never sees concrete classes: a *prior* is anything with
``sample(theta_prev (N, D), rng) -> (N, D)`` and a *likelihood* anything with
``log_likelihood(theta (N, D), points (K, 3)) -> (N,)`` (see the protocols
below). A second-order prior also has ``init_state(particles, rng) -> (N, S)``
and ``sample_state(theta_prev, state, rng) -> (theta, state)``: the filter
then keeps that per-particle state (``Tracker.state``, e.g. velocities) and
resamples it with its particles.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from ..core.kinematics import forward_kinematics
from .annealed import ALPHA, SHRINK, AnnealSettings, anneal_layers
from .resampling import SCHEMES, effective_sample_size, log_normalise, resample
from ..core.skeleton import Skeleton
from ..errors import ArgumentError
from ..observation.threads import step_threads, using_threads

__all__ = ["PriorLike", "LikelihoodLike", "Estimate", "Tracker", "DegenerateWeightsWarning",
           "ESTIMATORS", "check_options"]

ESTIMATORS = ("angles", "positions")


class DegenerateWeightsWarning(RuntimeWarning):
    """No particle had a usable weight; the weights were reset to uniform."""


@runtime_checkable
class PriorLike(Protocol):
    def sample(self, theta_prev: np.ndarray, rng: np.random.Generator) -> np.ndarray: ...


@runtime_checkable
class LikelihoodLike(Protocol):
    def log_likelihood(self, theta: np.ndarray, points: np.ndarray) -> np.ndarray: ...


def check_options(resampling: str, ess_threshold: float, estimator: str) -> None:
    """Raise ``ValueError`` for a resampling scheme, ESS threshold or estimator the filter does not take."""
    if resampling not in SCHEMES:
        raise ArgumentError(f"unknown resampling scheme {resampling!r}; choose from {', '.join(SCHEMES)}")
    if not (0.0 < float(ess_threshold) <= 1.0):
        raise ArgumentError(f"ess_threshold must be in (0, 1], got {ess_threshold}")
    if estimator not in ESTIMATORS:
        raise ArgumentError(f"estimator must be one of {ESTIMATORS}, got {estimator!r}")


@dataclass(frozen=True)
class Estimate:
    """The filter's output for one frame.

    Attributes
    ----------
    frame : int — index of the step (0 = the first frame after initialisation)
    theta : (D,) — weighted mean of the particles' angles
    positions : (J, 3) metres — every point of the model at the estimate
    ess : float — effective sample size after weighing, in [1, N]
    log_likelihood : float — log p(Z_t | estimate); nan for a frame without points
    resampled : bool
    degenerate : bool — the weights had to be reset
    n_points : int — points used this frame
    timings : dict — seconds spent in ``predict``, ``weigh``, ``estimate``, ``resample`` and ``total``; with
        annealed layers also ``layers`` and each ``layer_m`` (``layer_m_weigh`` its likelihood), with the
        recovery ``recovery`` (:meth:`Tracker._timings`)
    betas : tuple — the β of every annealed layer before the final one (empty without layers)
    """

    frame: int
    theta: np.ndarray
    positions: np.ndarray
    ess: float
    log_likelihood: float
    resampled: bool
    degenerate: bool
    n_points: int
    timings: dict = field(default_factory=dict)
    betas: tuple = ()


def _check_points(points) -> np.ndarray:
    if points is None:
        return np.zeros((0, 3))
    pts = np.asarray(points, dtype=np.float64)
    if pts.size == 0:
        return np.zeros((0, 3))
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ArgumentError(f"points must have shape (K, 3), got {pts.shape}")
    finite = np.all(np.isfinite(pts), axis=1)
    if not finite.all():
        # NaN/inf points (stereo drop-outs) carry no information: drop them
        pts = pts[finite]
    return pts


def _predict(prior, likelihood, particles, rng):
    """``(θ_t (N, D), positions (N, J, 3) or None)``: the prior's draw, with the positions of every
    point when the prior computed them anyway (``sample_positions``, the projection-based priors) and
    the likelihood can weigh positions (``log_likelihood_positions``) — forward kinematics is then
    not run twice. Both paths draw the same poses from the same ``rng``."""
    sample_positions = getattr(prior, "sample_positions", None)
    if sample_positions is not None and hasattr(likelihood, "log_likelihood_positions"):
        theta, positions = sample_positions(particles, rng)
        return np.asarray(theta, dtype=np.float64), positions
    return np.asarray(prior.sample(particles, rng), dtype=np.float64), None


class Tracker:
    """A sequential importance-resampling particle filter over poses.

    Parameters
    ----------
    model : Skeleton — the tracking model
    prior : PriorLike — ``p(θ_t | θ_{t-1})``
    likelihood : LikelihoodLike — ``p(Z_t | θ_t)``, the weights; one that also holds a static pose prior
        (:class:`artrack.priors.trunk.TrunkWeighted`) names the likelihood alone ``data``, which
        :attr:`Estimate.log_likelihood` reports
    n_particles : int ≥ 1
    rng : numpy.random.Generator — the only source of randomness
    initial_theta : (D,) — the pose the filter starts at (all particles equal)
    initial_spread : float or (D,) — optional std of Gaussian noise added to the
        initial particles (clipped into the box); 0 by default
    resampling : one of :data:`artrack.filter.resampling.SCHEMES`
    ess_threshold : float in (0, 1] — resample when ESS < threshold · N; 1.0
        (default) resamples every frame, as the paper's filter
    estimator : "angles" (default, the paper's) or "positions"
    keep_history : keep every frame's :class:`Estimate` in ``history`` (off by
        default so that a live stream's memory stays constant)
    layers : K ≥ 1 annealed layers a frame (:mod:`.annealed`; 1, the default, is the plain filter)
    anneal_alpha, anneal_shrink : the layers' surviving share α and diffusion factor c
    anneal_partitions : None, or DoF index arrays that the layers diffuse in turn (partitioned layers,
        :func:`.annealed.body_partitions`)
    recovery : None, or a search within the frame (:class:`artrack.filter.recovery.BodyPartRecovery`: anything
        with ``search(theta (D,), points, rng, score, motion) -> (theta_r, score_r)`` and ``n_inject(N) -> M``;
        ``motion`` is the estimate's last step θ̂_{t-1} − θ̂_{t-2}, None at first): after
        weighing, the best particle is searched again part by part and, when the result explains the points
        better, it replaces the M lowest-weighted particles (weighed by the likelihood like the others, each
        with the best particle's state). None (the default) is the filter above, bit for bit.
    anneal_points : None (default: every point) or the most points an intermediate layer weighs (evenly
        spread, scaled: :class:`.annealed.AnnealSettings`); the final weights are on every point
    threads : "auto" (default: Numba's whole pool, one thread while the machine is busy) or a number ≥ 1 of
        threads for the compiled kernels of a step (:mod:`artrack.observation.threads`); it changes no number
    """

    def __init__(self, model: Skeleton, prior: PriorLike, likelihood: LikelihoodLike, n_particles: int,
                 rng: np.random.Generator, initial_theta=None, *, initial_spread=0.0,
                 resampling: str = "systematic", ess_threshold: float = 1.0, estimator: str = "angles",
                 keep_history: bool = False, layers: int = 1, anneal_alpha: float = ALPHA,
                 anneal_shrink: float = SHRINK, anneal_partitions=None, recovery=None, threads="auto",
                 anneal_points=None):
        if not isinstance(model, Skeleton):
            raise TypeError(f"model must be a Skeleton, got {type(model).__name__}")
        if not isinstance(prior, PriorLike):
            raise TypeError("prior must have a sample(theta_prev, rng) method")
        if not isinstance(likelihood, LikelihoodLike):
            raise TypeError("likelihood must have a log_likelihood(theta, points) method")
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy.random.Generator (e.g. numpy.random.default_rng(seed))")
        n = int(n_particles)
        if n != n_particles or n < 1:
            raise ArgumentError(f"n_particles must be a positive integer, got {n_particles!r}")
        check_options(resampling, ess_threshold, estimator)
        self.anneal = AnnealSettings(layers, anneal_alpha, anneal_shrink, anneal_points)
        self.anneal_partitions = None if anneal_partitions is None else [np.asarray(p, dtype=np.int64)
                                                                         for p in anneal_partitions]
        if recovery is not None and not (callable(getattr(recovery, "search", None)) and
                                         callable(getattr(recovery, "n_inject", None))):
            raise TypeError("recovery must have search(theta, points, rng, score, motion) and n_inject(n) methods")
        self.recovery = recovery
        if threads != "auto" and (isinstance(threads, bool) or not isinstance(threads, (int, np.integer))
                                  or threads < 1):
            raise ArgumentError(f"threads must be 'auto' or a number of threads >= 1, got {threads!r}")
        self.threads = threads
        self.recovered = 0  # frames at which the recovery's pose was injected
        self.model, self.prior, self.likelihood = model, prior, likelihood
        self.n_particles, self.rng = n, rng
        self.resampling, self.ess_threshold, self.estimator = resampling, float(ess_threshold), estimator
        theta0 = model.zero_pose() if initial_theta is None else initial_theta
        theta0, single = model.check_theta(theta0, "initial_theta")
        if not single:
            raise ArgumentError(f"initial_theta must be one pose of shape ({model.n_dof},)")
        if not model.within_limits(theta0[0], atol=1e-9):
            raise ArgumentError("initial_theta lies outside the model's joint limits")
        particles = np.repeat(model.clip(theta0), n, axis=0)
        spread = np.broadcast_to(np.asarray(initial_spread, dtype=float), (model.n_dof,))
        if np.any(spread < 0):
            raise ArgumentError("initial_spread must be non-negative")
        if np.any(spread > 0):
            particles = model.clip(particles + rng.standard_normal(particles.shape) * spread)
        self.particles = particles
        # the last two estimates, the first the initial pose: the recovery continues their motion
        self.previous_thetas = [model.clip(theta0)[0]]
        # a second-order prior (models/priors/dynamics.py) carries a state per particle, e.g. its velocity
        self.state = prior.init_state(particles, rng) if hasattr(prior, "init_state") else None
        self.log_weights = np.full(n, -np.log(n))
        self.frame = 0
        self.keep_history = bool(keep_history)
        self.history: list[Estimate] = []

    # ------------------------------------------------------------------ helpers
    @property
    def weights(self) -> np.ndarray:
        """Normalised weights (N,)."""
        return log_normalise(self.log_weights)[0]

    def _estimate(self, weights: np.ndarray):
        theta = weights @ self.particles
        theta = self.model.clip(theta)
        if self.estimator == "angles":
            positions = forward_kinematics(self.model, theta)
        else:
            positions = np.einsum("n,njk->jk", weights, forward_kinematics(self.model, self.particles))
        return theta, positions

    # --------------------------------------------------------------------- step
    def step(self, points) -> Estimate:
        """Advance one frame with the points ``(K, 3)`` of that frame (metres); returns the estimate.

        The compiled kernels use :attr:`threads` (:func:`artrack.observation.threads.step_threads`): the
        numbers are the same for every count, only the time differs."""
        with using_threads(step_threads(self.threads)):
            return self._step(points)

    def _step(self, points) -> Estimate:
        pts = _check_points(points)
        t0 = time.perf_counter()
        if self.state is None:
            predicted, positions = _predict(self.prior, self.likelihood, self.particles, self.rng)
        else:
            predicted, self.state = self.prior.sample_state(self.particles, self.state, self.rng)
            predicted, positions = np.asarray(predicted, dtype=np.float64), None
        if predicted.shape != self.particles.shape:
            raise ArgumentError(f"the prior returned shape {predicted.shape}, expected {self.particles.shape}")
        self.particles = predicted
        betas = ()
        # every frame has the same stages (0 where a stage did not run), so that runs can average them
        layer_times = {f"layer_{m}{part}": 0.0 for m in range(1, self.anneal.layers) for part in ("", "_weigh")}
        t_layers = time.perf_counter()
        if self.anneal.layers > 1 and len(pts):  # the layers' search within the frame (annealed.py)
            self.particles, self.state, self.log_weights, betas = anneal_layers(
                self.prior, self.likelihood, self.particles, self.state, self.log_weights, pts, self.rng,
                self.anneal, self.resampling, self.anneal_partitions, timings=layer_times)
            positions = None
        t1 = time.perf_counter()
        degenerate = False
        t_recovery = 0.0
        if len(pts):
            loglik = np.asarray(self.likelihood.log_likelihood(self.particles, pts) if positions is None
                                else self.likelihood.log_likelihood_positions(positions, pts), dtype=np.float64)
            log_w = self.log_weights + loglik
            if self.recovery is not None:
                t_recovery = time.perf_counter()
                log_w = self._recover(log_w, loglik, pts)
                t_recovery = time.perf_counter() - t_recovery
        else:
            log_w = self.log_weights
        # a particle whose likelihood is NaN is invalid, not evidence: it gets weight 0
        log_w = np.where(np.isnan(log_w), -np.inf, log_w)
        if np.any(log_w == np.inf):
            raise ArgumentError(f"frame {self.frame}: the likelihood returned +inf for some particle")
        try:
            weights, log_sum = log_normalise(log_w)
            # keep the normalised weights in log space (exp underflows to 0 for hopeless particles)
            self.log_weights = log_w - log_sum
        except FloatingPointError:
            warnings.warn(f"frame {self.frame}: no particle has a usable weight (all -inf or NaN); "
                          f"weights reset to uniform", DegenerateWeightsWarning, stacklevel=2)
            weights = np.full(self.n_particles, 1.0 / self.n_particles)
            self.log_weights = np.log(weights)
            degenerate = True
        ess = effective_sample_size(weights)
        t2 = time.perf_counter()
        theta, positions = self._estimate(weights)
        self.previous_thetas = (self.previous_thetas + [theta])[-2:]
        if len(pts):  # the estimate's likelihood alone, without a static pose prior the weights may hold
            data = getattr(self.likelihood, "data", self.likelihood)
            est_ll = float(np.asarray(data.log_likelihood(theta[None, :], pts))[0])
        else:
            est_ll = float("nan")
        t3 = time.perf_counter()
        resampled = False
        if self.n_particles > 1 and ess < self.ess_threshold * self.n_particles + 1e-9:
            idx = resample(weights, self.rng, self.resampling)
            self.particles = self.particles[idx]
            if self.state is not None:  # a particle's velocity goes with it
                self.state = self.state[idx]
            self.log_weights = np.full(self.n_particles, -np.log(self.n_particles))
            resampled = True
        t4 = time.perf_counter()
        est = Estimate(frame=self.frame, theta=theta, positions=positions, ess=ess, log_likelihood=est_ll,
                       resampled=resampled, degenerate=degenerate, n_points=len(pts), betas=tuple(betas),
                       timings=self._timings(t0, t_layers, t1, t2, t3, t4, layer_times, t_recovery))
        if self.keep_history:
            self.history.append(est)
        self.frame += 1
        return est

    def _timings(self, t0, t_layers, t1, t2, t3, t4, layer_times, t_recovery) -> dict:
        """The frame's seconds per stage. The paper's filter (one layer, no recovery) has ``predict``,
        ``weigh``, ``estimate``, ``resample`` and ``total``; with annealed layers ``predict`` is the prior's
        draw alone, ``layers`` all intermediate layers and ``layer_m`` / ``layer_m_weigh`` layer m and its
        likelihood; with the recovery ``recovery`` is its search and ``weigh`` no longer includes it."""
        out = {"predict": t1 - t0, "weigh": t2 - t1}
        if self.anneal.layers > 1:
            out["predict"] = t_layers - t0
            out["layers"] = t1 - t_layers
            out.update(layer_times)
        if self.recovery is not None:
            out["recovery"] = t_recovery
            out["weigh"] = t2 - t1 - t_recovery
        out.update({"estimate": t3 - t2, "resample": t4 - t3, "total": t4 - t0})
        return out

    def _recover(self, log_w, loglik, pts):
        """The recovery's pose in place of the lowest-weighted particles; the new log-weights (N,)."""
        log_w = np.where(np.isnan(log_w), -np.inf, log_w)  # an invalid particle is replaced first
        if not np.isfinite(log_w).any():
            return log_w
        best = int(np.argmax(log_w))
        last = self.previous_thetas
        motion = None if len(last) < 2 else last[-1] - last[-2]
        theta, score = self.recovery.search(self.particles[best], pts, self.rng, float(loglik[best]), motion)
        if not (np.isfinite(score) and score > loglik[best]):
            return log_w
        # the M lowest-weighted particles, never the best one unless it is the only one
        m = self.recovery.n_inject(self.n_particles)
        order = np.argsort(log_w, kind="stable")
        worst = order[:m] if self.n_particles == 1 else order[order != best][:min(m, self.n_particles - 1)]
        self.particles = self.particles.copy()
        self.particles[worst] = theta
        if self.state is not None:
            self.state = self.state.copy()
            self.state[worst] = self.state[best]
        log_w = log_w.copy()
        log_w[worst] = self.log_weights[worst] + score
        self.recovered += 1
        return log_w

    def run(self, frames, progress=None) -> list[Estimate]:
        """Step through an iterable of point clouds; ``progress(i)`` is called after each frame."""
        out = []
        for i, pts in enumerate(frames):
            out.append(self.step(pts))
            if progress is not None:
                progress(i)
        return out
