"""The output directory of ``artrack track``, written and read back.

``DIR/metrics.json``
    the run's metrics (:func:`artrack.experiments.run.run_tracking`) and settings.
``DIR/estimate.npz``
    ``theta`` (T, D) estimated angles (row 0: the initial pose), ``positions``
    (T, J, 3) every model point at the estimate, ``truth`` (T, L, 3) the
    recorded end-effectors (absent when tracking recorded points without
    truth), ``end_effectors`` (L,) point indices, ``joint_names``, ``dof_names``,
    ``bones`` (B, 2), ``ess`` and ``log_likelihood`` per tracked frame, the point
    clouds concatenated as ``points`` (ΣK, 3) with ``counts`` (T,) (as
    :func:`artrack.io.pointclouds.pack_frames` lays them out, like ``artrack simulate``),
    ``camera_centre`` (3,), and the fit measure per tracked frame: ``fit_share``
    (share of points within 3 cm of the skin), ``fit_distance`` (mean
    point-to-skin distance) and ``lost`` (bool). Metres and radians.
``DIR/estimate.bvh``
    the tracked motion on the tracking skeleton, playable in any BVH viewer.
``DIR/error.png``
    the error per frame, per limb.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._files import atomic_path
from ._json import write_json
from .bvh import Motion, write_bvh
from .pointclouds import pack_frames, unpack_frames
from ..errors import RunDirError

__all__ = ["save_run", "load_run", "RunOutput"]


def save_run(out_dir, result, clip, *, extras: dict | None = None) -> Path:
    """Write a run's files into ``out_dir`` (created if needed); returns the directory.

    ``extras`` maps a file name to a function ``write(path)`` that writes it
    (the command line passes the error figure this way: this module knows
    nothing of plotting); each is written to a temporary name and moved into place.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    metrics = dict(result.metrics)
    metrics["frame_time"] = clip.frame_time
    write_json(out / "metrics.json", metrics)
    pts, counts = pack_frames(clip.points)
    arrays = dict(theta=result.theta, positions=result.positions, end_effectors=clip.model.end_effectors,
                  joint_names=np.array(clip.model.joint_names), dof_names=np.array(clip.model.dof_names),
                  bones=clip.model.bones, ess=result.ess, log_likelihood=result.log_likelihood,
                  points=pts, counts=counts, camera_centre=np.asarray(clip.camera_centre, float),
                  frame_time=np.array(clip.frame_time))
    for key in ("fit_share", "fit_distance", "lost"):  # the ground-truth-free fit measure, when the run has it
        if getattr(result, key, None) is not None:
            arrays[key] = np.asarray(getattr(result, key))
    if result.truth is not None:
        arrays["truth"] = result.truth
        arrays["error_per_frame"] = result.error_per_frame
    with atomic_path(out / "estimate.npz") as tmp:
        np.savez_compressed(tmp, **arrays)
    write_bvh(out / "estimate.bvh", Motion(clip.model, result.theta, clip.frame_time))
    for name, write in (extras or {}).items():
        with atomic_path(out / name) as tmp:
            write(tmp)
    return out


@dataclass(frozen=True)
class RunOutput:
    """A run directory read back (see the module docstring for the fields)."""

    metrics: dict
    theta: np.ndarray
    positions: np.ndarray
    truth: np.ndarray | None
    end_effectors: np.ndarray
    joint_names: tuple
    bones: np.ndarray
    points: list
    camera_centre: np.ndarray
    frame_time: float


def load_run(run_dir) -> RunOutput:
    d = Path(run_dir)
    npz, mj = d / "estimate.npz", d / "metrics.json"
    for f in (npz, mj):
        if not f.is_file():
            raise FileNotFoundError(f"{f} not found: is {d} the output directory of 'artrack track'?")
    try:
        with np.load(npz, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise RunDirError(f"{npz}: not a readable estimate file ({exc})") from None
    need = ["theta", "positions", "end_effectors", "joint_names", "bones", "points", "counts"]
    missing = [k for k in need if k not in data]
    if missing:
        raise RunDirError(f"{npz}: missing arrays {missing}")
    try:
        clouds = unpack_frames(data["points"], data["counts"])
    except ValueError as exc:
        raise RunDirError(f"{npz}: {exc}") from None
    return RunOutput(metrics=json.loads(mj.read_text()), theta=data["theta"], positions=data["positions"],
                     truth=data.get("truth"), end_effectors=data["end_effectors"],
                     joint_names=tuple(str(n) for n in data["joint_names"]), bones=data["bones"],
                     points=clouds, camera_centre=data.get("camera_centre", np.zeros(3)),
                     frame_time=float(data.get("frame_time", 1 / 30)))
