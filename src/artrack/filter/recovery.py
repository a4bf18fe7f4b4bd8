"""Body-part recovery within a frame: each part of the best particle searched again against the cloud.

A motion prior learned on other people spreads each limb as much as THEY
moved it; an arm that rises 10 cm a frame, a kick or a fast step moves
further than that spread, and the filter falls behind. The annealed layers
(:mod:`artrack.filter.annealed`) search the whole pose at once with the
prior's own (shrunk) noise, so they fall behind too. The body's parts are
nearly independent given the torso (an arm's points say nothing about the
other arm), so each part can be searched on its own, cheaply:

1. the torso group (the root's position and rotation, the spine and the
   neck) of the frame's best particle θ* is refitted by a short annealed
   search over those DoFs alone (:func:`~artrack.search.limbs.grouped_anneal`),
   the limbs held;
2. the four limbs (shoulder and elbow, hip and knee) are refitted side by side,
   one group each, from the result; each limb's winner replaces the limb's
   angles when it scores better with the other limbs held;
3. the combined pose θ_r, if it explains the cloud better than θ*
   (log p(Z | θ_r) > log p(Z | θ*)), replaces the ``inject`` particles
   (default one) with the lowest weights, each keeping θ*'s velocity; they
   are weighed like every other particle, so θ_r dominates the resampling only
   where it explains the points markedly better than every particle of the
   prior (replacing more of the particles did not track better:
   docs/tried-and-not-kept.md).

The torso is searched first (``torso="before"``, the default) because that
tracked the shared clips best (the torso after the limbs, or not at all:
docs/tried-and-not-kept.md), though on a synthetic arm that rises fast moving
the torso first explains part of the misplaced arm's points
(``tests/filter/test_recovery.py``).

People turn faster than that step: the shared kick spins three times, and the
shared walker turning left turns by more than it too (docs/tracker-defaults.md,
"Turns"). The torso's search therefore also starts from the heading (the
root's rotation about the vertical) turned by each of :data:`HEADING_TURNS`
(radians a reference frame) and, given the motion, from the torso's motion
continued; each start is refitted by the same anneal and the best of them, if
it gains :data:`TURN_MARGIN` (1 nat) over the refit from the particle's own
heading, competes as the torso's refit. Leave-one-clip-out the turns track the
kick and the walk better, and the margin keeps an extra start from winning by
chance on a person raising both arms (docs/tracker-defaults.md, "Turns").

A turned start moves the limbs in one of two ways (``turn_limbs``, default :data:`TURN_LIMBS`): rigidly
with the torso ("rigid", the spin itself), or keeping each limb's world rotation
(:func:`~artrack.core.euler.keep_world_rotations` on the shoulders and hips: "kept"), so that limbs the
filter already fitted to the points stay on them while the torso turns under them. After a spin the
kick's tracks had the heading behind with the arms fitted to the points anyway; the truth explained the
cloud better, but a rigidly turned torso carried the arms off their points and lost far more, so no rigid
start reached it. And whichever start wins the torso's refit, its limbs are refitted too, side by side
with those of the plain refit, and it is taken only if it still gains the margin then: a torso turned
under limbs that stayed is favoured by them, one turned with them penalised, until both sets of limbs
have been refitted. Leave-one-clip-out, kept turns chosen after the limbs' refit track the kick, and the
shared clips on average, better than rigid turns (docs/tracker-defaults.md, "Turning the torso under the limbs");
kept turns chosen at the torso's refit, and both kinds of start together, were not kept
(docs/tried-and-not-kept.md).

With the trunk prior in the weights (:mod:`artrack.priors.trunk`: the likelihood handed in is a
:class:`~artrack.priors.trunk.TrunkWeighted`), the torso's search also starts from the same body
with the torso's angles against the pelvis set to the prior's mean and the pelvis turned to keep the torso
where it was (:func:`~artrack.priors.trunk.resplit_trunk`): a move along the direction the points
cannot see, which the torso's search alone cannot make (the pelvis's tilt drags the legs along), so a
track that drifted into a tilted pelvis under a bent torso can come back.

The search's spread per DoF is a bound on how far a person moves in one
frame, not a learned variance: :data:`LIMB_STEP` rad for a limb's angles,
:data:`TORSO_STEP` rad for the torso's and :data:`ROOT_STEP` m for the root's
position, for frames :data:`REFERENCE_FRAME_TIME` apart (scaled linearly with
the frame time, floored by the anneal at 5 mm and 0.01 rad).

What it changes. The filter's proposal becomes a mixture of the prior and
this data-driven jump; the injected particles are weighed by the likelihood
alone, so the filter no longer samples the prior's posterior exactly — the
trade a tracker makes to keep up with motion its prior has not seen
(particle injection from a detector, as in Isard & Blake's ICONDENSATION,
without its importance correction). The paper's protocol never uses it
(``TrackConfig.recovery`` is off there).

With ``max_points`` (default :data:`SEARCH_POINTS`: None, every point) the searches rank poses on at most
that many of the frame's points, evenly spread, their sum scaled back to the whole cloud's
(:class:`~artrack.observation.subsample.SubsampledLikelihood`): the refits compare poses near each other,
and the likelihood's cost grows with the points. The choice between the particle's own torso and another
start, and the recovered pose the filter compares with the best particle and weighs, are scored on every
point.

Cost: ``(T + 4) · n · layers`` evaluations of the likelihood a frame in two
batches, ``T`` the torso's starts (1 + 4 turns + the motion continued: 6, and
the resplit start with the trunk prior: 7; ``n`` = 24, ``layers`` = 3: 720, or
792, against 1500 for 500 particles and 3 annealed layers), and ``4 · n · layers``
(288) more in a frame where a start other than the particle's own wins the torso's refit (its limbs
refitted too); "both" turns add 4 torso starts (288).
"""

from __future__ import annotations

import numpy as np

from ..core.skeleton import TRANSLATION, Skeleton
from ..errors import ArgumentError
from ..search.limbs import LIMBS, grouped_anneal
from ..priors.state.dynamics import root_dofs

__all__ = ["BodyPartRecovery", "TORSO_JOINTS", "LIMB_STEP", "TORSO_STEP", "ROOT_STEP", "HEADING_TURNS",
           "TURN_MARGIN", "REFERENCE_FRAME_TIME", "SEARCH_POINTS",
           "COMPILED_SEARCH"]

#: the joints of the torso group, besides the root (the spine, the neck); absent ones are skipped
TORSO_JOINTS = ("spine", "neck")
#: how far (std) a limb's angles are searched from the best particle's, radians a reference frame
LIMB_STEP = 0.15
#: the torso's rotations, radians a reference frame
TORSO_STEP = 0.05
#: the root's position, metres a reference frame
ROOT_STEP = 0.03
#: what a group's refit must gain, in nats of the log-likelihood per DoF it moves, to be kept. Akaike's
#: penalty (1: a fit of k free parameters to noise alone gains about k/2 nats on average) keeps the gentle
#: gestures' tracks where they were without the search, but loses more than that on fast motion
#: (docs/tried-and-not-kept.md). So every gain counts by default.
PENALTY = 0.0
#: when the torso group is searched: before the limbs, after them, or not at all
TORSO_ORDERS = ("before", "after", "off")
TORSO_ORDER = "before"
#: the heading turns (radians a reference frame) the torso's search also starts from (see the module
#: docstring); () searches from the best particle's heading alone
HEADING_TURNS = (-0.6, -0.3, 0.3, 0.6)
#: what a start other than the best particle's own (a turned heading, the motion continued) must gain over
#: the refit from it, in nats, to be taken: the extra starts are five more tries at the same fit, and on a
#: person raising both arms without turning one of them would otherwise win by chance (see the docstring)
TURN_MARGIN = 1.0
#: how a turned start moves the limbs: "rigid" (with the torso), "kept" (each limb keeps its world rotation,
#: so limbs fitted to the points stay on them while the torso turns under them) or "both" (two starts a turn)
TURN_LIMB_MODES = ("rigid", "kept", "both")
TURN_LIMBS = "kept"
#: the most points of a frame the searches weigh (evenly spread; the result is scored on all of them); None:
#: every point (docs/benchmarks.md, "Layers and recovery on a share of the points")
SEARCH_POINTS = None
#: whether the searches' per-group weights and moves come from the compiled kernels (:mod:`artrack.search._limbs_numba`:
#: the same random draws, the numbers equal to the NumPy form's to rounding; a track then differs from the NumPy
#: form's in its last bits, and from there on as any perturbation of a particle filter does). The NumPy form's
#: small array calls, a few dozen a layer, cost more than the searches' own arithmetic
COMPILED_SEARCH = True
#: the frame time the steps are given for (30 Hz)
REFERENCE_FRAME_TIME = 1.0 / 30.0


def _nats(value, name: str) -> float:
    """``value`` as a float number of nats >= 0, or an :class:`ArgumentError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
            or not (np.isfinite(value) and value >= 0):
        raise ArgumentError(f"{name} must be a finite number of nats >= 0, got {value!r}")
    return float(value)


class BodyPartRecovery:
    """The search of the module docstring for ``model`` and ``likelihood`` (anything with
    ``log_likelihood(theta (N, D), points (K, 3)) -> (N,)``).

    Parameters
    ----------
    frame_time : seconds between frames (the steps scale with it)
    n : particles a group's search runs with (≥ 2)
    layers : the searches' annealed layers (≥ 1)
    inject : how many of the filter's particles the recovered pose replaces (≥ 1)
    torso : "before" (default :data:`TORSO_ORDER`), "after" the limbs, or "off"
    penalty : nats per DoF a group's refit must gain to be kept (default :data:`PENALTY`, 0)
    heading_turns : radians a reference frame the torso's search also turns the heading by (default
        :data:`HEADING_TURNS`; () for none, and none on a skeleton whose root has no rotation about the
        vertical)
    turn_margin : nats a turned (or continued) start must gain over the plain refit to be taken (default
        :data:`TURN_MARGIN`)
    resplit : with a trunk-weighted likelihood, also start the torso's search from the trunk prior's mean
        (:func:`~artrack.priors.trunk.resplit_trunk`; default True)
    turn_limbs : how a turned start moves the limbs: "kept" (default :data:`TURN_LIMBS`: each keeps its world
        rotation), "rigid" (with the torso) or "both" (two starts a turn); see the module docstring
    max_points : the most points the searches weigh (default :data:`SEARCH_POINTS`; None: every point)
    """

    def __init__(self, model: Skeleton, likelihood, *, frame_time: float = REFERENCE_FRAME_TIME, n: int = 24,
                 layers: int = 3, inject: int = 1, torso: str | None = None, penalty: float | None = None,
                 heading_turns=None, turn_margin: float | None = None, resplit: bool = True,
                 turn_limbs: str | None = None, max_points: int | None = SEARCH_POINTS):
        if not isinstance(model, Skeleton):
            raise TypeError(f"model must be a Skeleton, got {type(model).__name__}")
        if not (np.isfinite(frame_time) and frame_time > 0):
            raise ArgumentError(f"frame_time must be positive, got {frame_time}")
        if int(n) != n or n < 2:
            raise ArgumentError(f"the recovery's search needs n >= 2 particles, got {n}")
        if int(layers) != layers or layers < 1:
            raise ArgumentError(f"the recovery's search needs layers >= 1, got {layers}")
        if isinstance(inject, bool) or int(inject) != inject or inject < 1:
            raise ArgumentError(f"inject must be a number of particles >= 1, got {inject}")
        order = TORSO_ORDER if torso is None else torso
        if order not in TORSO_ORDERS:
            raise ArgumentError(f"torso must be one of {', '.join(TORSO_ORDERS)}, got {order!r}")
        self.torso = order
        self.penalty = _nats(PENALTY if penalty is None else penalty, "penalty")
        self.model, self.likelihood = model, likelihood
        from ..observation.subsample import SubsampledLikelihood

        # what the searches rank poses by; the result is scored by ``likelihood`` on every point
        self.max_points = None if max_points is None else SubsampledLikelihood(likelihood, max_points).max_points
        self.search_likelihood = likelihood if max_points is None else SubsampledLikelihood(likelihood, max_points)
        self.n, self.layers, self.inject = int(n), int(layers), int(inject)
        r = float(frame_time) / REFERENCE_FRAME_TIME
        root = int(np.flatnonzero(np.asarray(model.parents) < 0)[0])
        trunk = model.joint_dofs((model.joint_names[root], *TORSO_JOINTS))
        self.groups = {"torso": trunk}
        for limb, joints in LIMBS.items():
            dofs = model.joint_dofs(joints)
            if dofs.size:
                self.groups[limb] = dofs
        kind = np.asarray(model.dof_kind)
        step = np.where(kind == TRANSLATION, ROOT_STEP, TORSO_STEP)
        limb_dofs = np.concatenate([d for k, d in self.groups.items() if k != "torso"] or [np.zeros(0, np.int64)])
        step[limb_dofs] = LIMB_STEP
        self.step = step * r
        turns = HEADING_TURNS if heading_turns is None else heading_turns
        try:
            turns = np.asarray(turns, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise ArgumentError(f"heading_turns must be numbers (radians), got {heading_turns!r}") from None
        if not np.all(np.isfinite(turns)):
            raise ArgumentError(f"heading_turns must be finite (radians), got {turns.tolist()}")
        heading = [d for d in root_dofs(model, heading=True) if kind[d] != TRANSLATION]
        self.heading = int(heading[0]) if heading else None
        self.turns = turns * r if self.heading is not None else np.zeros(0)
        self.turn_margin = _nats(TURN_MARGIN if turn_margin is None else turn_margin, "turn_margin")
        self.turn_limbs = TURN_LIMBS if turn_limbs is None else turn_limbs
        if self.turn_limbs not in TURN_LIMB_MODES:
            raise ArgumentError(f"turn_limbs must be one of {', '.join(TURN_LIMB_MODES)}, got {self.turn_limbs!r}")
        from ..core.euler import joint_axes

        # the limbs' first joints (ball joints), which a "kept" turn leaves pointing where they were
        self.limb_roots = tuple(j[0] for j in LIMBS.values() if j[0] in model.joint_names
                                and joint_axes(model, model.index(j[0]))[0].size == 3)
        if not isinstance(resplit, bool):
            raise ArgumentError(f"resplit must be True or False, got {resplit!r}")
        from ..priors.trunk import TrunkPrior, resplittable, trunk_dofs

        trunk = getattr(likelihood, "trunk", None)  # a TrunkWeighted likelihood's prior
        usable = isinstance(trunk, TrunkPrior) and resplittable(model) \
            and set(trunk_dofs(model)) <= set(trunk.dof_names)
        self.trunk = trunk if resplit and usable else None
        # the torso's angles against the pelvis the resplit start sets (the prior may weigh the hips too)
        self.trunk_mean = None if self.trunk is None else self.trunk.mean_of(trunk_dofs(model))
        self.last_report: dict | None = None

    def __repr__(self):
        return f"BodyPartRecovery({self.model.name!r}, n={self.n}, layers={self.layers}, inject={self.inject})"

    def n_inject(self, n_particles: int) -> int:
        """How many of ``n_particles`` the recovered pose replaces: ``inject``, at most all of them."""
        return min(self.inject, int(n_particles))

    def _search(self, theta, groups, points, rng, ahead=None):
        """Every group in ``groups`` refitted from ``theta`` side by side: (G, D) winners and their (G,)
        log-likelihoods.

        ``theta`` (D,), or (G, D): each group's own start. ``ahead`` (D,): a second start, the motion
        continued; half of each group's particles start there.
        """
        D = self.model.n_dof
        G = len(groups)
        mask = np.zeros((G, D), bool)
        for g, dofs in enumerate(groups):
            mask[g, dofs] = True
        starts = np.broadcast_to(np.asarray(theta, dtype=np.float64).reshape(-1, D), (G, D))
        X = np.repeat(starts[:, None, :], self.n, axis=1)  # (G, n, D)
        if ahead is not None:
            h = self.n // 2
            X[:, h:] = np.where(mask[:, None, :], ahead[None, None, :], X[:, h:])
            X[:, h + 1:] += rng.standard_normal((G, self.n - h - 1, D)) * self.step * mask[:, None, :]
            X[:, 1:h] += rng.standard_normal((G, h - 1, D)) * self.step * mask[:, None, :]
        else:
            X[:, 1:] += rng.standard_normal((G, self.n - 1, D)) * self.step * mask[:, None, :]
        # the first particle of each group is θ itself: a search never ends worse than it started
        fits, ll = grouped_anneal(self.model, self.search_likelihood, points, X, rng, self.layers, mask,
                                  return_scores=True, fast=COMPILED_SEARCH)
        return fits, np.asarray(ll, dtype=np.float64)

    def _torso(self, theta, score, points, rng, report, ahead=None):
        """The torso group refitted from ``theta``, from its heading turned by each of the turns, from
        ``ahead`` (the torso's motion continued) and from the resplit trunk: ``[(pose, log-likelihood)]``,
        the refit from ``theta`` itself first and, when another start's refit gains :attr:`turn_margin` over
        it, that one second (the caller refits the limbs of both before it chooses). A refit that gains no
        more than the penalty over ``theta`` is replaced by ``theta``."""
        trunk = self.groups["torso"]
        starts = [theta]
        if self.turns.size:
            turned = np.repeat(theta[None, :], self.turns.size, axis=0)
            turned[:, self.heading] += self.turns
            kept = self.turn_limbs in ("kept", "both") and bool(self.limb_roots)
            if self.turn_limbs in ("rigid", "both") or not kept:
                starts.extend(turned)
            if kept:
                from ..core.euler import keep_world_rotations

                before = np.broadcast_to(theta, turned.shape)
                starts.extend(keep_world_rotations(self.model, before, turned, self.limb_roots))
        if ahead is not None:
            moved = theta.copy()
            moved[trunk] = ahead[trunk]
            starts.append(moved)
        if self.trunk is not None:  # the torso's bend handed back to the pelvis (module docstring)
            from ..priors.trunk import resplit_trunk

            starts.append(resplit_trunk(self.model, theta, self.trunk_mean))
        starts = self.model.clip(np.array(starts))
        fits, ll = self._search(starts, [trunk] * len(starts), points, rng)
        best = int(np.argmax(ll))
        keep = self.penalty * len(trunk)
        out = [(fits[0], float(ll[0])) if ll[0] - score > keep else (theta, score)]
        if best != 0 and ll[best] - ll[0] >= self.turn_margin and ll[best] - score > keep:
            out.append((fits[best], float(ll[best])))
        report["torso"] = max(s for _, s in out) - score
        return out

    def _limbs(self, candidates, points, rng, report, ahead=None):
        """Every limb of each candidate pose refitted side by side, in one batch: ``[(pose, log-likelihood)]``,
        one for each ``(pose, log-likelihood)`` of ``candidates``. Each limb's winner replaces the limb's
        angles when it gains more than the penalty with the other limbs held; the combination is kept when
        it explains the points better than the candidate."""
        names = [k for k in self.groups if k != "torso"]
        if not names:
            return list(candidates)
        groups = [self.groups[k] for k in names]
        starts = np.array([pose for pose, _ in candidates for _ in groups])
        winners, ll = self._search(starts, groups * len(candidates), points, rng, ahead)
        combined = np.array([pose for pose, _ in candidates])
        for c, (_, score) in enumerate(candidates):
            # each winner against the pose it started from; the limbs are independent, so gains add
            for g, (k, dofs) in enumerate(zip(names, groups)):
                gain = float(ll[c * len(groups) + g] - score)
                if c == 0:
                    report[k] = gain
                if gain > self.penalty * len(dofs):
                    combined[c, dofs] = winners[c * len(groups) + g][dofs]
        scores = np.asarray(self.search_likelihood.log_likelihood(combined, points), dtype=np.float64)  # one batch
        return [(combined[c], float(s)) if s > score else (pose, score)
                for c, ((pose, score), s) in enumerate(zip(candidates, scores))]

    def search(self, theta, points, rng: np.random.Generator, score: float | None = None, motion=None):
        """``(theta_r (D,), score_r)``: the pose refitted part by part, and log p(Z | theta_r).

        ``score``: log p(Z | theta) when the caller has it. ``motion`` (D,): the estimate's last step
        (θ̂_{t-1} − θ̂_{t-2}); the limbs are then also searched from ``theta + motion``, so that a limb that
        keeps moving is met where it goes. ``last_report`` gives each group's gain, and ``"turned"`` whether
        a start other than the particle's own torso was taken.
        """
        theta = self.model.clip(np.asarray(theta, dtype=np.float64).reshape(-1))
        ahead = None
        if motion is not None:
            ahead = self.model.clip(theta + np.asarray(motion, dtype=np.float64).reshape(-1))
        if score is None:
            score = float(self.likelihood.log_likelihood(theta[None, :], points)[0])
        start, full = theta, score
        if self.search_likelihood is not self.likelihood:  # the searches' own score of the start
            score = float(self.search_likelihood.log_likelihood(theta[None, :], points)[0])
        report = {"start": score, "turned": False}
        candidates = [(theta, score)]
        if self.torso == "before":
            candidates = self._torso(theta, score, points, rng, report, ahead)
        # a start other than the particle's own torso is taken only if it still gains the margin once the
        # limbs of both have been refitted: a torso turned under the limbs (or with them) is otherwise
        # favoured or penalised by limbs that were fitted to the other torso
        results = self._limbs(candidates, points, rng, report, ahead)
        shared = self.search_likelihood is not self.likelihood  # the searches weighed a share of the points
        on_all = False  # whether ``score`` is on every point
        if shared and len(results) > 1:
            # the choice between the particle's own torso and another start is made on every point
            full_scores = self.likelihood.log_likelihood(np.array([pose for pose, _ in results]), points)
            results = [(pose, float(s)) for (pose, _), s in zip(results, np.asarray(full_scores, np.float64))]
            on_all = True
        theta, score = results[0]
        if len(results) > 1 and results[1][1] - score >= self.turn_margin:
            theta, score = results[1]
            report["turned"] = True
        if self.torso == "after":
            if on_all:  # back to the searches' score
                score, on_all = float(self.search_likelihood.log_likelihood(theta[None, :], points)[0]), False
            candidates = self._torso(theta, score, points, rng, report, ahead)
            theta, score = max(candidates, key=lambda c: c[1])
        report["end"] = score
        self.last_report = report
        if shared:  # the result scored on every point, never worse than the start
            if not on_all:
                score = full if theta is start else float(self.likelihood.log_likelihood(theta[None, :], points)[0])
            if not score >= full:
                theta, score = start, full
            report.update(start=full, end=score)  # the groups' gains stay the searches' (on the share)
        return theta, score
