"""Front or back: which of two heading hypotheses half a turn apart a person faces.

A cloud fused from cameras all round a person (a full-cylinder skin, no
camera centre) looks nearly alike from the front and from the back: a body
of cylinders is symmetric under a half-turn except where the joints' limits
are not — elbows and knees bend one way only. The start therefore fits both
senses (each its own pose search and its own bone lengths,
:func:`artrack.initialisation.start.initialise`) and compares their search
scores summed over the first frames. Where the two are within
:data:`TIE_PER_POINT` log units a point and frame of each other (:data:`FULL_SKIN_TIE`
times that for a fused cloud, which has no camera to see free space) the cloud
cannot tell them apart, and the anatomy decides (:func:`hands_forward`): because the elbows bend forward, a person's hands hang or are held in front of
the shoulders' plane far more often than behind it (the shared recordings:
in front in every frame of 6 of 10 clips, 0.02–0.26 m on average; the
exception is running, arms swung back, −0.02 m), while the mirrored fit of
the same points puts them behind. A fit that explains the cloud clearly
better wins regardless.
"""

from __future__ import annotations

import numpy as np

from ..core.kinematics import forward_kinematics
from ..core.skeleton import Skeleton
from ..errors import ArgumentError

__all__ = ["hands_forward", "choose_sense", "sense_kept", "keep_both_senses", "tie_for", "TIE_PER_POINT",
           "FULL_SKIN_TIE"]

#: score difference (log units per point and frame) under which two senses count as a tie: a fraction of
#: the per-point scores' spread between restarts of the same search (a few hundredths a point)
TIE_PER_POINT = 0.01
#: how much wider the tie is for a fused cloud (the full skin): no camera, so no free-space term; the senses
#: differ only where the joints' limits and the natural-pose preference tell them apart, by a few ties a point
#: at most, and a bone fit that missed a limb in the right sense loses by as much (a wrong sense taken on
#: such a gap is a track half a turn off; both senses kept costs the tracker a few frames of half its particles)
FULL_SKIN_TIE = 5.0


def hands_forward(model: Skeleton, poses) -> float:
    """Mean distance (m) of the wrists in front of their shoulders along the body's facing, over ``poses`` (F, D).

    The facing is the root's heading (``pelvis.Ry``; 0 faces +Z), the distance is measured horizontally.
    """
    poses = np.atleast_2d(np.asarray(poses, float))
    P = forward_kinematics(model, poses)
    h = poses[:, model.dof_index("pelvis.Ry")]
    f = np.stack([np.sin(h), np.zeros_like(h), np.cos(h)], axis=1)
    d = [np.einsum("fk,fk->f", P[:, model.index(w)] - P[:, model.index(s)], f)
         for w, s in (("l_wrist", "l_shoulder"), ("r_wrist", "r_shoulder"))]
    return float(np.mean(d))


def choose_sense(scores, forward, points: int, tie_per_point: float = TIE_PER_POINT) -> tuple[int, str]:
    """Index of the hypothesis to keep and why: ``"score"`` or ``"hands"`` (a tie settled by the anatomy).

    ``scores``: the hypotheses' summed search scores (higher is better) over the frames; ``forward``: their
    :func:`hands_forward`; ``points``: the points scored, summed over the frames; ``tie_per_point``: the tie's
    width a point (default :data:`TIE_PER_POINT`; :func:`tie_for` gives a skin's).
    """
    scores = np.asarray(scores, float)
    if len(scores) != len(forward) or len(scores) == 0:
        raise ArgumentError(f"choose_sense needs one score and one hands_forward value per hypothesis, "
                            f"got {len(scores)} and {len(forward)}")
    order = np.argsort(-scores)
    if len(scores) == 1 or scores[order[0]] - scores[order[1]] > tie_per_point * points:
        return int(order[0]), "score"
    a, b = int(order[0]), int(order[1])
    return (a, "score") if forward[a] >= forward[b] else (b, "hands")


def tie_for(skin: str) -> float:
    """The front/back tie a point for a skin: :data:`TIE_PER_POINT`, :data:`FULL_SKIN_TIE` times wider for
    the full skin (fused clouds)."""
    return TIE_PER_POINT * (FULL_SKIN_TIE if skin == "full" else 1.0)


def sense_kept(by: str) -> str:
    """What the start hands the tracker for a :func:`choose_sense` verdict ``by``: ``"decided"`` where the
    scores decided (one sense), ``"both kept"`` where they tied (the anatomy's pick first, the other sense
    kept alive as half the filter's particles until the frames decide)."""
    if by not in ("score", "hands"):
        raise ArgumentError(f"a sense is chosen by 'score' or 'hands', got {by!r}")
    return "decided" if by == "score" else "both kept"


def keep_both_senses(tracker, theta_other) -> None:
    """Start the second half of ``tracker``'s particles at ``theta_other`` (D,), the sense the start could not
    rule out (:attr:`artrack.initialisation.start.Initialisation.theta0_other`); the first half stays at the
    start's pose. The filter's weights then decide between the two from the frames that follow. None: nothing
    changes. The particles' dynamic state (a second-order prior's velocities) is drawn again for the new set.
    """
    if theta_other is None:
        return
    other = np.asarray(theta_other, float)
    if other.shape != (tracker.model.n_dof,):
        raise ArgumentError(f"theta_other must be one pose of shape ({tracker.model.n_dof},), got {other.shape}")
    other = tracker.model.clip(other[None, :])[0]
    n = len(tracker.particles)
    tracker.particles[n - n // 2:] = other
    if getattr(tracker, "state", None) is not None and hasattr(tracker.prior, "init_state"):
        tracker.state = tracker.prior.init_state(tracker.particles, tracker.rng)
