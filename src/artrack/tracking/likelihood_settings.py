"""What a track's likelihood is told about the person and the sensor (issue 11).

* :func:`head_extension`: how far the skin reaches beyond the recorded head point, measured on the first
  cloud (``TrackConfig.head``; :func:`artrack.observation.likelihood.measure_head_extension`);
* :func:`ray_noise`: the depth noise κ (1/m, σ_z = κ z²) the likelihood weighs each point's ray by
  (``TrackConfig.rays``; "Depth noise along the ray" in :mod:`artrack.observation.likelihood`), from the clip's
  own value or its camera model;
* :func:`kernel_precision`: the likelihood kernel's arithmetic (``TrackConfig.precision``);
* :func:`sequence_depth_noise` and :func:`check_depth_noise`: κ from a point-cloud file's stereo camera, and
  a user's κ checked;
* :func:`trunk_prior` and :func:`weigh_trunk`: the static prior on the torso's angles against the pelvis
  that the filter's weights include (``TrackConfig.trunk``; :mod:`artrack.priors.trunk`).

Each takes a :class:`~artrack.tracking.run.Clip` and a :class:`~artrack.tracking.run.TrackConfig`
(or plain values); :mod:`artrack.tracking.run` re-exports them.
"""

from __future__ import annotations

import numpy as np

from ..core.kinematics import forward_kinematics
from ..errors import ArgumentError

__all__ = ["head_extension", "ray_noise", "kernel_precision", "sequence_depth_noise", "check_depth_noise", "trunk_prior",
           "weigh_trunk"]


def head_extension(clip, config, library) -> float:
    """The skin's head extension (m) of a track of ``clip`` by ``config.head`` (0 when it cannot be measured)."""
    from ..observation.likelihood import measure_head_extension

    if config.head == "joint" or (config.head == "auto" and library is None) or not clip.points:
        return 0.0
    pose = np.asarray(forward_kinematics(clip.model, clip.model.clip(clip.theta[0]))).reshape(-1, clip.model.n_joints, 3)
    ext = measure_head_extension(clip.model, pose[0], clip.points[0])
    return 0.0 if ext is None else ext


def ray_noise(clip, config, library) -> float:
    """The depth noise κ (1/m) the likelihood weighs each ray by, per ``config.rays``: the clip's own
    (``Clip.depth_noise``), else its camera model's, else 0 (the paper's distance; also for a fused cloud)."""
    if config.rays == "off" or (config.rays == "auto" and library is None):
        return 0.0
    if getattr(clip, "skin", "half") != "half":
        return 0.0
    known = getattr(clip, "depth_noise", None)  # (clips pickled before the field have none)
    if known is not None:
        return float(known)
    camera = getattr(clip, "camera", None)
    return 0.0 if camera is None else camera.depth_noise


def kernel_precision(config, library) -> str:
    """"single" or "double": the likelihood kernel's arithmetic per ``config.precision`` ("auto": single with a
    library prior, double when the variances are learned from a clip: the paper's protocol unchanged).
    ``library``: the run's prior library, or anything standing for one (a name); None when learned from a clip."""
    if config.precision == "auto":
        return "double" if library is None else "single"
    return config.precision


def sequence_depth_noise(sequence) -> float | None:
    """The depth noise κ (1/m) of the stereo camera a point-cloud file names (``artrack simulate`` writes its
    ``fx``, ``baseline`` and ``sigma_disparity``), or None when the file does not say."""
    from ..simulation.sensor import depth_noise_sigma

    cam = getattr(sequence, "camera", None)
    if not isinstance(cam, dict) or not all(k in cam for k in ("fx", "baseline", "sigma_disparity")):
        return None
    try:  # σ_z at 1 m is κ
        with np.errstate(divide="ignore", invalid="ignore"):
            kappa = float(depth_noise_sigma(1.0, float(cam["fx"]), float(cam["baseline"]),
                                            float(cam["sigma_disparity"])))
    except (TypeError, ValueError, ZeroDivisionError):
        return None
    return kappa if np.isfinite(kappa) and kappa >= 0 else None


def check_depth_noise(depth_noise):
    """A sensor's depth noise κ (1/m): None (unknown) or a finite number >= 0 (an :class:`ArgumentError`
    naming it otherwise)."""
    from ..observation.likelihood import check_depth_noise as check

    if depth_noise is None:
        return None
    try:
        return check(depth_noise)
    except TypeError as e:  # a user's value: one kind of error for every way it is wrong
        raise ArgumentError(str(e)) from None


def trunk_prior(config, library, learn_from=None, clip=None, start=None, model=None):
    """The :class:`~artrack.priors.trunk.TrunkPrior` of a track by ``config.trunk``, or None.

    "off": none (the paper's weights). "auto": the library's, when the prior comes from a library that
    has one (a file written before the trunk prior has none); none when the variances are learned from a
    clip (the paper's protocol unchanged). "on": the library's, else one fitted to the angles of the clip
    the variances are learned from (``learn_from``, default ``clip`` itself).

    ``start``: the track's start pose (D,) radians of ``model`` (default ``clip``'s); with
    ``config.stance`` "start" the prior's hip means are its angles
    (:func:`~artrack.priors.trunk.at_stance`), with "library" (or no ``start``) they stay the
    library's or the fitted clip's.
    """
    from ..priors.trunk import at_stance, fit_trunk

    if config.trunk == "off":
        return None
    if library is not None:
        trunk = getattr(library, "trunk_prior", None)
    elif config.trunk == "auto":
        return None
    else:
        src = learn_from if learn_from is not None else clip
        trunk = None if src is None else fit_trunk(src.model, [src.theta])
    if trunk is None or start is None or config.stance != "start":
        return trunk
    if model is None and clip is None:
        raise ArgumentError("the start pose's stance needs the model it is a pose of (model= or clip=)")
    return at_stance(trunk, model if model is not None else clip.model, start)


def weigh_trunk(likelihood, trunk, model):
    """``likelihood`` times ``trunk`` (:class:`~artrack.priors.trunk.TrunkWeighted`), or as it is when
    ``trunk`` is None or ``model`` lacks its DoFs (another skeleton)."""
    from ..priors.trunk import TrunkWeighted

    if trunk is None or any(n not in model.dof_names for n in trunk.dof_names):
        return likelihood
    return TrunkWeighted(likelihood, trunk, model)
