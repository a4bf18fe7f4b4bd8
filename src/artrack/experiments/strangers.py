"""Simulated strangers: a shared clip's recorded body scaled, turned about the vertical and moved across the
room, filmed by one or several simulated stereo cameras (merged, the floor cropped or kept) — the test data of
tracking from point clouds alone (:func:`artrack.tracking.points.track_points`)."""

from __future__ import annotations

import os

import numpy as np

from ..tracking.clip import prepare_clip

__all__ = ["simulate_stranger"]


def _rot_y(deg):
    a = np.deg2rad(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def simulate_stranger(bvh, *, scale: float = 1.0, turn_deg: float = 0.0, shift=(0.0, 0.0, 0.0), frames: int = 16,
                      points: int = 1000, cameras: int = 1, floor: bool = False, sensor_seed: int = 0,
                      start: int = 0) -> dict:
    """A shared clip's recorded body made a stranger: scaled, turned, moved, filmed.

    The recorded positions of the tracking model's points are scaled by
    ``scale`` about the root's floor point at frame 0, turned ``turn_deg``
    about the vertical through it and moved by ``shift`` (m). ``cameras = 1``:
    one stereo camera 3 m in front of the subject (its centre is returned);
    ``cameras > 1``: that many cameras on a circle of 3 m around the subject
    at 1.2 × chest height, their clouds merged and no camera centre (a fused
    multi-camera cloud). ``floor``: keep the floor in the clouds (else it is
    cropped, as fused Kinect clouds often are). Y is up.

    Returns a dict: ``clouds`` (list of T (K_t, 3)), ``truth`` (T, L, 3)
    end-effector positions, ``model`` (the true tracking model, scaled),
    ``heading`` (rad, the true root heading at frame 0), ``camera_centre``
    ((3,) or None), ``name``.
    """
    from ..core.humans import ground_truth_positions
    from ..simulation.sensor import StereoCamera, simulate_sequence, subject_frame

    clip = prepare_clip(bvh, frames, start=start, simulate=False)
    model = clip.model
    pos = ground_truth_positions(clip.recorded, model)
    o = pos[0, 0].copy()
    o[1] = 0.0
    P = ((pos - o) * scale) @ _rot_y(turn_deg).T + o + np.asarray(shift, float)
    true_model = model.replace(offsets=model.offsets * scale).with_radii(model.radii * scale)
    heading = float(np.mod(clip.theta[0, model.dof_index("pelvis.Ry")] + np.deg2rad(turn_deg), 2 * np.pi))
    opts = dict(floor=True, crop=None if floor else "auto", outliers=0.01)
    seq = np.random.SeedSequence(sensor_seed)
    if cameras == 1:
        cams = [StereoCamera.looking_at(P, model.joint_names)]
    else:
        centre, forward, chest = subject_frame(P[0], model.joint_names)
        target = np.array([centre[0], chest, centre[2]])
        cams = []
        for i in range(cameras):
            a = 2 * np.pi * i / cameras
            d = np.array([np.sin(a), 0.0, np.cos(a)])
            cams.append(StereoCamera.from_look_at(target + 3.0 * d + [0.0, 0.2 * chest, 0.0], target))
    per = [simulate_sequence(true_model, None, c, s, points, positions=P, **opts)
           for c, s in zip(cams, seq.spawn(len(cams)))]
    clouds = [np.concatenate([p[t] for p in per]) for t in range(len(P))]
    return {"clouds": clouds, "truth": P[:, model.end_effectors], "model": true_model, "heading": heading,
            "camera_centre": np.asarray(cams[0].centre, float) if cameras == 1 else None,
            "name": os.path.splitext(os.path.basename(str(bvh)))[0] if bvh is not None else "default"}
