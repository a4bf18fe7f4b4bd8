"""The output directory of ``artrack track``, written and read back.

``DIR/metrics.json``
    the run's metrics (:func:`artrack.tracking.run.run_tracking`) and settings.
``DIR/estimate.npz``
    ``theta`` (T, D) estimated angles (row 0: the initial pose), ``positions``
    (T, J, 3) every model point at the estimate, ``truth`` (T, L, 3) the
    recorded end-effectors (absent when tracking recorded points without
    truth), ``end_effectors`` (L,) point indices, ``joint_names``, ``dof_names``,
    ``bones`` (B, 2), ``ess`` and ``log_likelihood`` per tracked frame, the point
    clouds concatenated as ``points`` (ΣK, 3) with ``counts`` (T,) (as
    :func:`artrack.io.pointclouds.pack_frames` lays them out, like ``artrack simulate``),
    ``camera_centre`` (3,), ``radii`` (B,) the skin radius of every bone, and
    ``truth_positions`` (T, J, 3) the recorded positions of every model point
    (when the truth is the clip's own recording). Metres and radians. Folders
    written before ``radii`` and ``truth_positions`` existed read back with
    those fields None. The fit measure per tracked frame: ``fit_share``
    (share of points within 3 cm of the skin), ``fit_distance`` (mean
    point-to-skin distance) and ``lost`` (bool), when the run has it.
    "Per tracked frame": T − 1 rows, row i for frame i + 1 (frame 0 is the given start, not tracked).
    The model point ``spine`` sits at the pelvis by construction (a zero offset carrying the torso's
    rotation), so its positions equal ``pelvis``'s; the end-effectors are every point but it, so
    ``truth`` is ``truth_positions[:, end_effectors]`` where both exist. README.md, "The outputs",
    lists every key with its shape, unit and frame.
``DIR/estimate.bvh``
    the tracked motion on the tracking skeleton, playable in any BVH viewer.
``DIR/error.png``
    the error per frame, per limb.
``DIR/.artrack-run``
    the marker that makes ``DIR`` a run folder: JSON with the version and the files.

A run folder is written whole or not at all (:mod:`artrack.io._rundir_atomic`):
it is assembled in a hidden sibling ``.DIR.partial-<pid>-<random>`` and renamed
into place. When ``DIR`` already exists, it is replaced only if it is empty or a
run folder (it has the marker, or — from before the marker — nothing but the
files above) holding nothing its marker does not list (a user's ``notes.txt``
beside a run is refused by name, never deleted); anything else is refused with :class:`RunDirError` before any
work, so ``--out ~`` never wipes a home folder. The replacement is one atomic
``renameat2(RENAME_EXCHANGE)`` on Linux (two renames elsewhere), so an
interruption leaves the old run folder or the new one, never a mix.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._json import write_json
from ._npz import read_npz
from ._reading import check_regular_file, parse_json, read_input_text, shorten
from ._rundir_atomic import check_out_dir, staged_dir
from .bvh import Motion, write_bvh
from .pointclouds import pack_frames, unpack_frames
from ..errors import RunDirError

__all__ = ["save_run", "load_run", "RunOutput", "check_out_dir"]


def save_run(out_dir, result, clip, *, extras: dict | None = None) -> Path:
    """Write a run's files into ``out_dir`` (created if needed); returns the directory.

    ``extras`` maps a file name to a function ``write(path)`` that writes it
    (the command line passes the error figure this way: this module knows
    nothing of plotting). The folder appears whole or not at all (see the module docstring).
    """
    with staged_dir(out_dir) as out:
        _write_run(out, result, clip, extras)
    return Path(out_dir)


def _write_run(out: Path, result, clip, extras) -> None:
    metrics = dict(result.metrics)
    metrics["frame_time"] = clip.frame_time
    write_json(out / "metrics.json", metrics)
    pts, counts = pack_frames(clip.points)
    arrays = dict(theta=result.theta, positions=result.positions, end_effectors=clip.model.end_effectors,
                  joint_names=np.array(clip.model.joint_names), dof_names=np.array(clip.model.dof_names),
                  bones=clip.model.bones, ess=result.ess, log_likelihood=result.log_likelihood,
                  points=pts, counts=counts,  # fused clouds (no single camera): the origin, as clouds alone
                  camera_centre=np.zeros(3) if clip.camera_centre is None else np.asarray(clip.camera_centre, float),
                  frame_time=np.array(clip.frame_time), radii=np.asarray(clip.model.radii, float))
    for key in ("fit_share", "fit_distance", "lost"):  # the ground-truth-free fit measure, when the run has it
        if getattr(result, key, None) is not None:
            arrays[key] = np.asarray(getattr(result, key))
    coords = metrics.get("coordinates")  # the outputs' frame and the input -> canonical transform (issue 31)
    if isinstance(coords, dict) and "to_canonical" in coords:
        arrays["to_canonical"] = np.asarray(coords["to_canonical"], float)
        arrays["frame"] = np.array(str(coords.get("frame", "input")))
    if result.truth is not None:
        arrays["truth"] = result.truth
        arrays["error_per_frame"] = result.error_per_frame
        full = _recorded_positions(clip, result.truth)
        if full is not None:
            arrays["truth_positions"] = full
    np.savez_compressed(out / "estimate.npz", **arrays)
    write_bvh(out / "estimate.bvh", Motion(clip.model, result.theta, clip.frame_time))
    for name, write in (extras or {}).items():
        write(out / name)


def _recorded_positions(clip, truth) -> np.ndarray | None:
    """Every model point's recorded position (T, J, 3), when ``truth`` is the clip's own recording."""
    from ..core.humans import ground_truth_positions
    from ..errors import SkeletonError

    recorded = getattr(clip, "recorded", None)
    if recorded is None or clip.model.ground_truth is None:
        return None
    try:
        full = ground_truth_positions(recorded, clip.model)
    except SkeletonError:
        return None
    # a recorded point-cloud sequence carries its own truth and starts from another recording
    if full.shape[0] != len(truth) or not np.allclose(full[:, clip.model.end_effectors], truth, atol=1e-9):
        return None
    return full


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
    radii: np.ndarray | None = None            # (B,) metres; None in folders of older versions
    truth_positions: np.ndarray | None = None  # (T, J, 3) metres, when the truth is the clip's recording
    error_per_frame: np.ndarray | None = None  # (T-1,) metres, the tracked frames' error
    to_canonical: np.ndarray | None = None     # (4, 4) input -> canonical (+Y up) frame; None in older folders


def load_run(run_dir) -> RunOutput:
    """Read a run folder back; :class:`RunDirError` naming the file when one is missing, truncated or corrupt."""
    d = Path(run_dir)
    npz, mj = d / "estimate.npz", d / "metrics.json"
    if not d.is_dir():
        raise RunDirError(f"{d}: no such run folder (the output directory of 'artrack track')")
    for f in (npz, mj):
        if not f.exists():
            raise RunDirError(f"{f} not found: is {d} the output directory of 'artrack track'?")
        check_regular_file(f, "metrics" if f == mj else "estimate", RunDirError)  # a FIFO or device: refused
    data = read_npz(npz, RunDirError)
    need = ["theta", "positions", "end_effectors", "joint_names", "bones", "points", "counts"]
    missing = [k for k in need if k not in data]
    if missing:
        raise RunDirError(f"{npz}: missing arrays {missing}")
    _check_estimate(data, npz)
    try:
        clouds = unpack_frames(data["points"], data["counts"])
    except ValueError as exc:
        raise RunDirError(f"{npz}: {exc}") from None
    try:  # a regular file only, never blocking, at most METRICS_MAX_BYTES, nested at most MAX_NESTING deep
        metrics = parse_json(read_input_text(mj, "metrics", error=RunDirError), mj, RunDirError)
    except OSError as exc:
        raise RunDirError(f"{mj}: cannot read ({exc.strerror or exc})") from None
    _check_metrics(metrics, mj)
    return RunOutput(metrics=metrics, theta=data["theta"], positions=data["positions"],
                     truth=data.get("truth"), end_effectors=data["end_effectors"],
                     joint_names=tuple(str(n) for n in data["joint_names"]), bones=data["bones"],
                     points=clouds, camera_centre=data.get("camera_centre", np.zeros(3)),
                     frame_time=float(data.get("frame_time", 1 / 30)), radii=data.get("radii"),
                     truth_positions=data.get("truth_positions"), error_per_frame=data.get("error_per_frame"),
                     to_canonical=data.get("to_canonical"))


#: the keys of ``metrics.json`` that the viewer, the video and the summaries read, and the JSON types each
#: may have (any of them may be null or absent)
METRIC_TYPES = {"clip": (str,), "prior": (str,), "particles": (int,), "frames": (int,), "tracked_frames": (int,),
                "seed": (int,), "error_m": (int, float), "smoothness_m": (int, float), "fps": (int, float),
                "seconds_per_frame": (int, float), "truth_smoothness_m": (int, float)}


def _check_metrics(metrics, mj: Path) -> None:
    """A ``metrics.json`` is an object whose :data:`METRIC_TYPES` keys hold values of their type (or null)."""
    if not isinstance(metrics, dict):
        raise RunDirError(f"{mj}: must hold a JSON object, got {type(metrics).__name__}")
    for key, types in METRIC_TYPES.items():
        v = metrics.get(key)
        if v is not None and (isinstance(v, bool) or not isinstance(v, types)):
            want = "a string" if types == (str,) else "an integer" if types == (int,) else "a number"
            raise RunDirError(f"{mj}: key {key!r} must be {want} or null, got {shorten(v)} ({type(v).__name__})")


def _check_estimate(data: dict, npz: Path) -> None:
    """Shapes, dtypes and finiteness of an ``estimate.npz`` (what the renderer indexes with)."""
    def bad(msg):
        raise RunDirError(f"{npz}: {msg}")

    def real(k):
        a = data[k]
        if a.dtype.kind not in "iuf":
            bad(f"{k!r} must be numbers, got dtype {a.dtype}")
        if not np.all(np.isfinite(a)):
            bad(f"{k!r} holds non-finite values")
        return a

    theta, pos = real("theta"), real("positions")
    if theta.ndim != 2 or len(theta) < 1:
        bad(f"'theta' must have shape (T, D), got {theta.shape}")
    T = len(theta)
    if pos.ndim != 3 or pos.shape[0] != T or pos.shape[2] != 3:
        bad(f"'positions' must have shape ({T}, J, 3), got {pos.shape}")
    J = pos.shape[1]
    for k, shape in (("end_effectors", None), ("bones", 2)):
        a = data[k]
        if a.dtype.kind not in "iu" or (a.ndim != (1 if shape is None else 2)) or (shape and a.shape[1] != 2):
            bad(f"{k!r} must be integer point indices ({'L,' if shape is None else 'B, 2'}), got {a.shape} {a.dtype}")
        if a.size and (a.min() < 0 or a.max() >= J):
            bad(f"{k!r} indexes points outside the {J} of 'positions'")
    names = data["joint_names"]
    if names.dtype.kind != "U" or names.shape != (J,):
        bad(f"'joint_names' must be {J} strings, got {names.shape} {names.dtype}")
    if "truth" in data:
        tr = real("truth")
        if tr.shape != (T, len(data["end_effectors"]), 3):
            bad(f"'truth' must have shape ({T}, {len(data['end_effectors'])}, 3), got {tr.shape}")
    if "camera_centre" in data and real("camera_centre").shape != (3,):
        bad(f"'camera_centre' must have shape (3,), got {data['camera_centre'].shape}")
    if "frame_time" in data:
        ft = real("frame_time")
        if ft.shape != () or not ft > 0:
            bad(f"'frame_time' must be one positive number of seconds, got {ft!r}")
    real("points")
    if "radii" in data and (real("radii").shape != (len(data["bones"]),) or np.any(data["radii"] < 0)):
        bad(f"'radii' must be {len(data['bones'])} non-negative numbers (one a bone), got {data['radii'].shape}")
    if "truth_positions" in data and real("truth_positions").shape != (T, J, 3):
        bad(f"'truth_positions' must have shape ({T}, {J}, 3), got {data['truth_positions'].shape}")
    if "to_canonical" in data and real("to_canonical").shape != (4, 4):
        bad(f"'to_canonical' must have shape (4, 4), got {data['to_canonical'].shape}")
    if "error_per_frame" in data and real("error_per_frame").shape != (T - 1,):
        bad(f"'error_per_frame' must have shape ({T - 1},), got {data['error_per_frame'].shape}")
