"""Which way is up along an axis: a person's fit, right way up against upside down.

With no floor in the clouds (cropped, as fused clouds often are) the up axis
comes from the person's shape (:func:`artrack.initialisation.start._up_from_person`:
the axis a person stands along), and a shape says nothing of the axis' sense:
a cloud seen upside down is as tall, as wide and as person-sized. A camera's
own frame (x right, y down, z forward: the RealSense and Kinect SDKs', OpenCV's)
has its up along −Y, so "+Y" is wrong exactly there. The body decides: the
tracking model (standing on its feet, its head above its shoulders, its knees
and elbows bending the way they do) is fitted to the first frames both ways
up by the start's own quick search (the heading's curve of
:mod:`artrack.initialisation.quick`, its best pose refined by a local anneal,
with ``restarts`` = 2 the opposite heading's too, the better kept), and the sense
whose fits score better on average per point wins; a tie keeps "+". Upside
down, the legs must fit the arms and the head the crotch, so the right sense
scores better per point (tests/tracking/test_frames.py tracks a stranger in a
camera's frame and in a Z-up frame).
"""

from __future__ import annotations

import numpy as np

from .person import UP_AXES, PersonNotFoundError, estimate_height, find_person, up_rotation, voxel_downsample

__all__ = ["up_sense"]


def _fit_score(clouds, rng, skin, camera_centre, model_for, n_particles, layers, restarts, search_points) -> float:
    """The mean per-point score of the best of ``restarts`` global anneals a frame (canonical clouds)."""
    from ..core.humans import BUILTIN_STATURE
    from ..core.kinematics import forward_kinematics
    from ..observation.likelihood import HalfCylinderLikelihood
    from ..search.annealing import SearchScore, local
    from .quick import heading_scores

    try:
        persons = [voxel_downsample(find_person(P, None)[0], search_points) for P in clouds]
    except PersonNotFoundError:
        return -np.inf
    height = float(np.clip(estimate_height(persons, None), 0.9, 2.2))
    model = model_for(height)
    score = SearchScore(model, HalfCylinderLikelihood(model, camera_centre, sigma=0.03, tau=0.10, skin=skin))
    base = forward_kinematics(model, model.zero_pose()[None, :])[0]
    leg = float(base[0, 1] - base[model.index("l_ankle"), 1])
    out = []
    headings = np.arange(12) * (np.pi / 6)
    for C in persons:
        centre = np.median(C[:, [0, 2]], axis=0)
        root_y = float(np.percentile(C[:, 1], 0.3)) + leg + 0.02 * height / BUILTIN_STATURE
        # the quick start's heading curve (initialisation/quick.py), its best pose and the opposite heading's
        # refined by local anneals: upside down, no heading fits the legs to the arms
        curve, poses = heading_scores(model, score, C, centre, root_y, headings)
        k = int(np.argmax(curve))
        best = max(local(model, score, C, poses[j], rng, n=n_particles, layers=layers)[1]
                   for j in (k, (k + 6) % 12)[: max(1, int(restarts))])
        out.append(best / len(C))
    return float(np.mean(out))


def up_sense(clouds, axis: str, rng: np.random.Generator, *, model_for, skin: str, camera_centre=None,
             n_particles: int = 250, layers: int = 10, restarts: int = 2, frames: int = 3,
             search_points: int = 600) -> tuple[str, dict]:
    """``(name, diagnostics)``: ``axis`` ("y" or "z") or its opposite ("-y", "-z"), whichever way up the
    person in ``clouds`` (the first frames, (K, 3) metres, input frame) fits better (module docstring).

    ``frames`` of the clouds (first, middle, last) are fitted; ``camera_centre`` (3,) input frame or None;
    ``skin`` "half" or "full"; ``model_for(height)`` the tracking model of a person ``height`` metres tall
    (:func:`artrack.initialisation.start.scaled_human`). The diagnostics hold each sense's mean score per point.
    """
    clouds = list(clouds)
    pick = sorted({0, len(clouds) // 2, len(clouds) - 1})[: max(1, int(frames))]
    scores = {}
    for name in (axis, "-" + axis):
        R = up_rotation(UP_AXES[name])
        cam = None if camera_centre is None else R @ np.asarray(camera_centre, float).reshape(3)
        scores[name] = _fit_score([clouds[t] @ R.T for t in pick], rng, skin, cam, model_for, n_particles, layers,
                                  restarts, search_points)
    name = "-" + axis if scores["-" + axis] > scores[axis] else axis
    return name, {"scores_per_point": {k: (None if not np.isfinite(v) else round(v, 4)) for k, v in scores.items()},
                  "frames": pick, "chosen": name}
