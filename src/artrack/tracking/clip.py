"""A recording made ready for tracking: read, fitted and filmed (:func:`prepare_clip`), or recorded point
clouds started from a BVH pose (:func:`recorded_clip`).

:func:`prepare_clip` reads the recording (or takes the built-in motion),
builds the tracking model, fits its angles to every frame
(:func:`artrack.fit_angles`), and simulates the stereo camera's point cloud of
every frame from the *recorded* body (the recorded joint positions, dressed in
a body surface that is not the tracker's skin). The sensor has its own seed, so
every trial of a sweep sees the same data, as in the paper. A prepared clip is
plain data (picklable): a sweep prepares it once and sends it to every worker.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..core.humans import ground_truth_positions, default_motion
from ..core.skeleton import Skeleton
from ..errors import ArgumentError, short
from ..io.bvh import Motion, read_bvh
from .likelihood_settings import check_depth_noise, sequence_depth_noise

__all__ = ["Clip", "prepare_clip", "recorded_clip", "OutOfViewWarning"]


class OutOfViewWarning(UserWarning):
    """Some of the subject's recorded points lie outside the simulated camera's image."""


@dataclass(frozen=True, eq=False)
class Clip:
    """A recording made ready for tracking.

    Attributes
    ----------
    name : str — the clip's name (file stem, or ``"default"``)
    model : Skeleton — the tracking model
    theta : (T, D) — fitted model angles of every frame (the angular ground truth)
    truth : (T, L, 3) metres — recorded positions of the model's end-effectors
    fit_residual_m : float — mean distance between the fitted and recorded end-effectors
    points : list of T arrays (K_t, 3) metres — the simulated camera's point clouds
    camera : the :class:`artrack.simulation.sensor.StereoCamera` that saw them (None for recorded data; the
        first of ``cameras`` when several did)
    camera_centre : (3,) metres — the camera's optical centre (the skin's visible side faces it), or None for
        the fused clouds of several cameras (no single viewpoint: the full skin)
    frame_time : float seconds
    source : path of the BVH file, or None for the built-in motion
    recorded : Motion — the recording itself (its full skeleton and angles), or None
    placement : where the simulated cameras stand (:func:`artrack.simulation.rig.place_cameras`), or None
    visible : (T,) fraction of the recorded points per frame that a camera sees (inside its image; within
        the sensor's range for a rig's), or None
    skin : "half" (one camera at ``camera_centre``) or "full" (fused clouds, no single viewpoint)
    depth_noise : the sensor's depth noise κ (1/m, σ_z = κ z²) when it is known without a camera model (a
        recorded cloud's sensor), or None (the camera model's, or unknown)
    cameras : tuple of every simulated camera (one, or a rig's several; empty for recorded data)
    """

    name: str
    model: Skeleton
    theta: np.ndarray
    truth: np.ndarray
    fit_residual_m: float
    points: list
    camera: object
    camera_centre: np.ndarray
    frame_time: float
    source: str | None
    recorded: Motion
    placement: dict | None = None
    visible: np.ndarray | None = None
    skin: str = "half"
    depth_noise: float | None = None
    cameras: tuple = ()

    @property
    def n_frames(self) -> int:
        return len(self.points) if self.points else self.theta.shape[0]


def _load_motion(bvh) -> Motion:
    if bvh is None:
        return default_motion()
    if isinstance(bvh, Motion):
        return bvh
    return read_bvh(bvh)


def prepare_clip(bvh=None, frames: int | None = None, *, points: int = 1000, sensor_seed: int = 0,
                 start: int = 0, camera=None, sensor_options: dict | None = None, fit_options: dict | None = None,
                 simulate: bool = True, frame_step: int = 1, depth_noise: float = 1.0, occlusion=None,
                 cameras="auto") -> Clip:
    """Read, fit and film a clip.

    Parameters
    ----------
    bvh : path, Motion or None (the built-in motion)
    frames : number of frames to use from ``start`` (None: all)
    points : K, points a frame after subsampling
    sensor_seed : seed of the simulated camera (noise, drop-outs, outliers)
    camera : a :class:`artrack.simulation.sensor.StereoCamera`; default 3 m in front of
        the subject at chest height, facing it, or beside the path when that camera would not see
        every frame (:func:`artrack.simulation.framing.frame_path`; ``clip.placement`` says where)
    cameras : "auto" (that camera when it sees every frame within a depth camera's range, else as many
        along the path as it needs, their clouds fused: the full skin) or a count 1..8
        (:func:`artrack.simulation.rig.place_cameras`); not with ``camera``
    sensor_options : keywords for :func:`artrack.simulation.sensor.simulate_sequence`
    fit_options : keywords for :func:`artrack.fit_angles`
    simulate : False skips the camera (a clip to learn variances from only)
    frame_step, depth_noise, occlusion : the regimes of :mod:`artrack.simulation.perturbations` — keep
        every ``frame_step``-th frame (``frames`` counts the frames kept), multiply the camera's
        disparity noise by ``depth_noise``, hide half the body over the ``(start, stop)`` fractions
        of the clip given as ``occlusion``
    """
    from ..simulation.perturbations import occlude, parse_occlusion
    from ..manifold.fitting import fit_angles, model_for

    motion = _load_motion(bvh)
    if frames is not None and int(frames) < 2:
        raise ArgumentError(f"frames must be at least 2 (one to start from, one to track), got {frames}")
    if not 0 <= start < motion.n_frames:
        raise ArgumentError(f"start frame {start} is outside the clip's {motion.n_frames} frames")
    if int(frame_step) != frame_step or frame_step < 1:
        raise ArgumentError(f"frame_step must be a positive integer, got {short(frame_step)}")
    if not (np.isfinite(depth_noise) and depth_noise >= 0):
        raise ArgumentError(f"depth_noise must be a finite factor >= 0, got {short(depth_noise)}")
    window = parse_occlusion(occlusion)
    from ..simulation.rig import check_cameras

    cameras = check_cameras(cameras)
    if camera is not None and cameras != "auto":
        raise ArgumentError("give either a camera or a number of cameras, not both")
    step = int(frame_step)
    stop = motion.n_frames if frames is None else min(motion.n_frames, start + step * (int(frames) - 1) + 1)
    motion = motion.slice(start, stop, step)
    if motion.n_frames < 2:
        raise ArgumentError(f"the clip has {motion.n_frames} frame(s); tracking needs at least 2")
    model = model_for(motion)  # the built-in motion is already on the tracking model
    truth_all = ground_truth_positions(motion, model)
    truth = truth_all[:, model.end_effectors]
    if motion.skeleton is model:
        theta, residual = motion.theta.copy(), 0.0
    else:
        fit = fit_angles(motion, model, **(fit_options or {}))
        theta, residual = fit.theta, float(fit.residual_m)
    if simulate:
        # The camera films the *recorded* body: the recorded positions of the
        # model's points dressed in the sensor's own surface (capsules thicker
        # than the tracker's skin, a head sphere, an ellipsoid torso), so the
        # tracker is never judged against its own skin model.
        from ..simulation.rig import film, place_cameras, seen_fraction

        if camera is None:
            # in front of the subject, beside the path when that camera would lose it, or several along it
            # when one would stand beyond a depth camera's range
            rig, placement = place_cameras(truth_all, model.joint_names, cameras=cameras)
        else:
            rig, placement = (camera,), {"mode": "given", "position": np.asarray(camera.centre, float).tolist()}
        within = placement["sensor_range_m"] if placement.get("range_limited") else None
        visible = seen_fraction(rig, truth_all, within)
        if depth_noise != 1.0:
            rig = tuple(c.replace(sigma_disparity=c.sigma_disparity * float(depth_noise)) for c in rig)
        clouds = film(model, truth_all, rig, np.random.SeedSequence(sensor_seed), points, within=within,
                      **(sensor_options or {}))
        # several cameras: the occluder hides the same half of the body from all (the first camera's right)
        clouds = occlude(clouds, rig[0], truth_all, window)
        camera = rig[0]
        centre = np.asarray(camera.centre, float) if len(rig) == 1 else None
        skin = "half" if len(rig) == 1 else "full"
    else:
        clouds, camera, centre, placement, visible, rig, skin = [], None, np.zeros(3), None, None, (), "half"
    name = "default" if motion.source is None else os.path.splitext(os.path.basename(motion.source))[0]
    return Clip(name=name, model=model, theta=theta, truth=truth, fit_residual_m=residual, points=clouds,
                camera=camera, camera_centre=centre, frame_time=motion.frame_time, source=motion.source, recorded=motion,
                placement=placement, visible=visible, skin=skin, cameras=tuple(rig))


def recorded_clip(sequence, init, init_frame: int = 0, camera_centre=None, depth_noise: float | None = None) -> tuple:
    """A clip of recorded point clouds, started from frame ``init_frame`` of the BVH ``init``.

    Parameters
    ----------
    sequence : :class:`artrack.io.pointclouds.PointCloudSequence`
    init : path or Motion — the recording that gives the model, the initial
        pose and (by default) the prior's variances
    camera_centre : (3,) metres; default the sequence's camera, else the origin
        (point clouds in the camera's own frame)
    depth_noise : the sensor's depth noise κ (1/m, σ_z = κ z²), or None (the file's camera's,
        :func:`sequence_depth_noise`, else unknown): ``Clip.depth_noise``

    Returns ``(clip, learn_clip)``: the clip to track, and the fitted
    recording to learn the prior from. The clip's ``truth`` is the sequence's
    recorded joints when it has them under the model's ground-truth names,
    else None (then only smoothness is measured).
    """
    learn = prepare_clip(init, simulate=False)
    if not 0 <= init_frame < learn.n_frames:
        raise ArgumentError(f"--init-frame {init_frame} is outside the {learn.n_frames} frames of {init}")
    if len(sequence) < 2:
        raise ArgumentError(f"the point-cloud sequence has {len(sequence)} frame(s); tracking needs at least 2")
    if camera_centre is None:
        camera_centre = sequence.camera_centre if sequence.camera_centre is not None else np.zeros(3)
    centre = np.asarray(camera_centre, float).reshape(3)
    truth = None
    if sequence.truth is not None and sequence.truth_names is not None:
        names = list(sequence.truth_names)
        # the truth may be named after the model's points (as `artrack simulate`
        # writes it) or after the recorded joints they stand for
        for wanted in ([learn.model.joint_names[i] for i in learn.model.end_effectors],
                       [learn.model.ground_truth[i] for i in learn.model.end_effectors]):
            if all(w in names for w in wanted):
                truth = np.asarray(sequence.truth)[:, [names.index(w) for w in wanted]]
                break
    name = os.path.splitext(os.path.basename(str(sequence.source or "points")))[0]
    clip = Clip(name=name, model=learn.model, theta=learn.theta[init_frame:init_frame + 1], truth=truth,
                fit_residual_m=learn.fit_residual_m, points=list(sequence.frames), camera=None,
                camera_centre=centre, frame_time=sequence.frame_time, source=sequence.source,
                recorded=learn.recorded,
                depth_noise=sequence_depth_noise(sequence) if depth_noise is None else check_depth_noise(depth_noise))
    return clip, learn
