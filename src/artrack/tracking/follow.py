"""Live folders: track point-cloud frames as a camera's software writes them (``artrack track --points DIR --follow``).

:class:`FrameWatcher` looks at a folder every ``poll`` seconds and gives each
new frame file (``.ply``, ``.npy``, ``.pcd``, or a depth ``.png`` with the
folder's ``intrinsics.json``) once it is complete: its size and modification
time unchanged over two looks (a file written then renamed into the folder is
complete at once, and still waits one look). Files are given in natural sort
order (``frame2`` before ``frame10``), never one before a file that sorts
earlier and is still being written; hidden files (a writer's temporary
``.frame7.npy``), files of other types and a frame that sorts before one
already given (the tracker cannot go back in time) are left out, the last
with a warning. A frame given too early after all (it cannot be read, and it
changes within :data:`GRACE_SECONDS`: its writer paused) is read again once
complete; one that cannot be read and does not change is an error naming it.

:func:`follow_folder` tracks them with :class:`~.points.PointStream`
(``artrack track``'s defaults; started from the first ``init_frames``
clouds, then one :meth:`~.points.PointStream.push` a frame), measures each
frame's fit (the share of points near the skin, :mod:`.fit_measure`) as it
goes, hands the run so far to ``save`` every few seconds (at most a tenth of
the time goes to saving) and at the end, and stops

* when ``stop()`` says so: 1 (Ctrl-C) takes the frames complete on disk at
  that moment (one more look after ``poll`` seconds finds those just
  finished) and tracks them, 2 (Ctrl-C again) stops after the current frame;
* after ``idle`` seconds of waiting without a new frame (time spent tracking
  does not count: a backlog never ends a run);
* after ``max_frames`` frames.

The run is what :func:`~.points.track_points` returns for the same clouds,
built frame by frame: the estimate and the (downsampled) clouds in the
clouds' own frame (``config.frame``, :mod:`.frames`; the tracker's canonical
one with ``"canonical"``), the transform in ``metrics["coordinates"]`` and
``metrics["initialisation"]``, the fit
measure of every tracked frame, and ``metrics["follow"]`` (frames seen and
tracked, why it stopped, what was left out). Fewer than two frames make no
run: an :class:`~artrack.errors.ArgumentError` says how many arrived.
"""

from __future__ import annotations

import time
import warnings
from collections import deque
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ..errors import ArgumentError, PointCloudError
from .config import TrackConfig

__all__ = ["FrameWatcher", "follow_folder", "POLL_SECONDS", "FrameSkippedWarning"]

#: seconds between two looks at the folder: a frame is complete after two looks that agree
POLL_SECONDS = 0.2
#: seconds a frame that cannot be read is watched for a change (its writer paused) before it is an error
GRACE_SECONDS = 2.0
#: the shortest time between two saves of the run so far, seconds
SAVE_SECONDS = 5.0


class FrameSkippedWarning(UserWarning):
    """A frame file of a followed folder was left out (another type, or it sorts before one already tracked)."""


class FrameWatcher:
    """The complete frame files of ``folder``, each given once, in natural sort order (see the module docstring).

    :meth:`look` returns the files that became complete since the last look; the frame type (suffix) is the
    first file's. Files of another type, and files that sort before one already given, are left out with a
    :class:`FrameSkippedWarning` and listed in :attr:`left_out`.
    """

    def __init__(self, folder):
        from ..io.pointclouds import FRAME_SUFFIXES

        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise PointCloudError(f"{self.folder}: --follow watches a folder; this is not one")
        self.suffixes = FRAME_SUFFIXES
        self.kind: str | None = None
        self.left_out: list = []
        self._stats: dict = {}     # name -> (size, mtime_ns) at the last look, of the files not given yet
        self._given: dict = {}     # name -> (size, mtime_ns) when it was given
        self._last = None          # natural key of the last file given

    def _stat(self, path) -> tuple | None:
        import os
        import stat

        try:
            st = os.stat(path)
        except OSError:  # gone between the listing and the stat (renamed away)
            return None
        if not stat.S_ISREG(st.st_mode):
            raise PointCloudError(f"{path}: is not a regular file; a frame of a followed folder must be one")
        return st.st_size, st.st_mtime_ns

    def _skip(self, name: str, why: str) -> None:
        self.left_out.append(name)
        warnings.warn(f"{self.folder / name}: {why}; left out", FrameSkippedWarning, stacklevel=3)

    def look(self) -> list:
        """The paths that are complete now and were not given before, in natural sort order."""
        import os

        from ..io.pointclouds import natural_key

        stats = {}
        with os.scandir(self.folder) as it:
            for e in it:
                suffix = os.path.splitext(e.name)[1].lower()
                if e.name.startswith(".") or suffix not in self.suffixes or e.name in self._given:
                    continue
                st = self._stat(e.path)
                if st is not None:
                    stats[e.name] = st
        ready = []
        for name in sorted(stats, key=natural_key):
            if self._stats.get(name) != stats[name] or stats[name][0] == 0:
                break  # still being written (or just appeared): it and every later name wait
            self._given[name] = stats[name]
            suffix = os.path.splitext(name)[1].lower()
            self.kind = self.kind or suffix
            if suffix != self.kind:
                self._skip(name, f"a {suffix} file in a folder of {self.kind} frames")
            elif self._last is not None and natural_key(name) < self._last:
                self._skip(name, "it sorts before a frame already tracked (frames are tracked in order)")
            else:
                self._last = natural_key(name)
                ready.append(self.folder / name)
        self._stats = {k: v for k, v in stats.items() if k not in self._given}
        return ready

    def settle(self, path: Path, poll: float, grace: float = GRACE_SECONDS) -> bool:
        """For a file given that could not be read: True once it has changed (a writer that paused longer than
        two looks) and is complete again (unchanged over two looks ``poll`` seconds apart); False when it stays
        as it was given for ``grace`` seconds (it is broken)."""
        given = self._given.get(path.name)
        current = self._stat(path)
        end = time.monotonic() + grace
        while current == given:
            if time.monotonic() >= end:
                return False
            time.sleep(poll)
            current = self._stat(path)
        while True:
            if current is None:
                raise PointCloudError(f"{path}: the frame file disappeared while it was being read")
            time.sleep(poll)
            again = self._stat(path)
            if again == current and current[0] > 0:
                self._given[path.name] = current
                return True
            current = again


class _Track:
    """The frames tracked so far: what :func:`follow_folder` saves."""

    def __init__(self):
        self.inputs = []       # the downsampled clouds, input frame (frame 0 first)
        self.theta, self.positions = [], []   # canonical
        self.ess, self.loglik, self.share, self.dist, self.degenerate = [], [], [], [], []
        self.timings: dict = {}
        self.prior = (None, None, None)  # (prior source, dynamics, regime)


def _camera_centre(kind: str | None, intrinsics):
    """A depth-image folder's camera centre (the intrinsics' ``position``, else the origin); None otherwise."""
    if kind != ".png":
        return None
    return np.asarray((intrinsics or {}).get("position", (0.0, 0.0, 0.0)), float).reshape(3)


def follow_folder(folder, *, config: TrackConfig | None = None, seed=0, skin: str = "auto", up: str | None = None,
                  max_points: int | None = None, init_frames: int = 5, frame_time: float = 1.0 / 30.0, crop=None,
                  depth_noise: float | None = None, idle: float | None = None, max_frames: int | None = None,
                  poll: float = POLL_SECONDS, stop=None, progress=None, save=None, name: str | None = None,
                  person="largest"):
    """Track the frames of ``folder`` as they appear; returns ``(result, clip)`` as :func:`~.points.track_points`.

    Parameters
    ----------
    folder : the folder a camera's software writes frames into
    config, seed, skin, up, max_points, depth_noise : as for :func:`~.points.track_points`
    init_frames : frames the start (person, size, first pose) looks at (fewer when the run stops before)
    frame_time : seconds between frames (``artrack track --fps``)
    crop : ``(lo (3,), hi (3,))`` metres in the input frame: points outside are dropped as each frame is read
    idle : seconds of waiting without a new frame after which the run ends; None: wait for ``stop``
    max_frames : end after this many frames
    poll : seconds between two looks at the folder
    stop : ``stop() -> int``: 0 go on, 1 track the frames complete now and end, 2 end after this frame
    progress : ``progress(frames, fps, fit_share)`` after each tracked frame (frames tracked so far, frames a
        second over the last ten, the frame's share of points within 3 cm of the skin)
    save : ``save(result, clip)``, called every few seconds and at the end with the run so far
    person : which person of several (as for :func:`~.points.track_points`): "largest", "nearest" or an
        index from the left; only that person's points are tracked and measured
    """
    from ..initialisation.people import parse_person
    from ..errors import ArtrackError
    from ..io.pointclouds import _folder_intrinsics, crop_box, read_frame

    config = TrackConfig() if config is None else config
    if idle is not None and not (np.isfinite(idle) and idle > 0):
        raise ArgumentError(f"idle must be a positive number of seconds, got {idle!r}")
    if max_frames is not None and int(max_frames) < 2:
        raise ArgumentError(f"max_frames must be at least 2, got {max_frames!r}")
    if not (np.isfinite(poll) and poll > 0):
        raise ArgumentError(f"poll must be a positive number of seconds, got {poll!r}")
    box = None if crop is None else crop_box(crop)
    watcher = FrameWatcher(folder)
    name = name or watcher.folder.name
    state = dict(stream=None, intrinsics=None, seen=0)
    first: list = []           # the clouds read before the start
    track = _Track()
    opts = dict(config=config, seed=seed, skin=skin, up=up, max_points=max_points, frame_time=frame_time,
                source=str(watcher.folder), depth_noise=depth_noise, person=parse_person(person))

    def start(clouds):
        from .points import PointStream

        s = PointStream(clouds, init_frames=min(init_frames, len(clouds)),
                        camera_centre=_camera_centre(watcher.kind, state["intrinsics"]), **opts)
        track.prior = _prior_choice(s, config, frame_time)
        _record_start(s, track, clouds[0])
        for c in clouds[1:]:
            _push(s, track, c, progress)
        return s

    def run(stopped: str):
        return _result(state["stream"], track, config, seed, name, str(watcher.folder), frame_time,
                       _follow_meta(state["seen"], track, stopped, watcher.left_out), warn=stopped != "running")

    def frame(path):
        if watcher.kind == ".png" and state["intrinsics"] is None:
            state["intrinsics"] = _folder_intrinsics(watcher.folder)
        try:
            cloud = read_frame(path, state["intrinsics"], crop=box)
        except PointCloudError:
            if not watcher.settle(path, poll):  # as it was given: broken, not still being written
                raise
            cloud = read_frame(path, state["intrinsics"], crop=box)
        state["seen"] += 1
        small = _downsample(cloud, max_points)
        if state["stream"] is None:
            first.append(small)
            if len(first) >= init_frames:
                state["stream"] = start(first)
        else:
            _push(state["stream"], track, small, progress)

    try:
        stopped = _loop(watcher, frame, state, stop, idle, max_frames, poll,
                        None if save is None else (lambda: save(*run("running"))))
        if state["stream"] is None:
            if len(first) < 2:
                raise ArgumentError(f"{watcher.folder}: {len(first)} frame(s) arrived before the end ({stopped}); "
                                    "tracking needs at least 2: no run was written")
            state["stream"] = start(first)
    except ArtrackError as exc:
        if save is None or state["stream"] is None or len(track.theta) < 2:
            raise
        save(*run(f"error: {exc}"))  # the frames tracked before a bad one are kept
        raise type(exc)(f"{exc} (the {len(track.theta)} frames tracked before it are saved)") from None
    result, clip = run(stopped)
    if save is not None:
        save(result, clip)
    return result, clip


def _loop(watcher: FrameWatcher, frame, state: dict, stop, idle, max_frames, poll, save) -> str:
    """Look, track, save until the end; returns why it ended ("interrupt", "idle" or "frames")."""
    pending: deque = deque()
    draining = False
    waiting_since = last_save = time.monotonic()
    save_cost = 0.0
    while True:
        level = 0 if stop is None else int(stop())
        if level >= 2:
            return "interrupt"
        if level >= 1 and not draining:  # the frames complete on disk now, then the end
            draining = True
            pending.extend(watcher.look())
            time.sleep(poll)
            pending.extend(watcher.look())
        if not pending:
            if draining:
                return "interrupt"
            new = watcher.look()
            if not new:
                if idle is not None and time.monotonic() - waiting_since >= idle:
                    return "idle"
                time.sleep(poll)
                continue
            pending.extend(new)
        frame(pending.popleft())
        if max_frames is not None and state["seen"] >= max_frames:
            return "frames"
        waiting_since = time.monotonic()
        if save is not None and state["stream"] is not None and waiting_since - last_save >= max(SAVE_SECONDS,
                                                                                                  10 * save_cost):
            save()
            last_save = time.monotonic()
            save_cost = last_save - waiting_since


def _downsample(cloud, max_points):
    from ..initialisation.person import DEFAULT_MAX_POINTS, voxel_downsample

    k = DEFAULT_MAX_POINTS if max_points is None else int(max_points)
    return voxel_downsample(cloud, k) if len(cloud) else np.zeros((0, 3))


def _record_start(stream, track: _Track, cloud) -> None:
    """Frame 0: the start pose (what the filter's particles start from) and its cloud."""
    from ..core.kinematics import forward_kinematics

    model = stream.model
    theta0 = model.clip(stream.initialisation.theta0[None, :])[0]
    track.inputs.append(stream.select(cloud))  # the tracked person's points (the gate starts at frame 0)
    track.theta.append(theta0)
    track.positions.append(forward_kinematics(model, theta0))


def _push(stream, track: _Track, cloud, progress) -> None:
    """One frame: the stream's estimate (canonical), its fit, the progress line."""
    from ..observation.likelihood import skin_fit

    t0 = time.perf_counter()
    est = stream.push(cloud)
    wall = time.perf_counter() - t0
    pos = np.asarray(est.positions)
    if getattr(stream, "frame", "input") != "canonical":
        pos = pos @ stream.rotation.T  # the tracker's canonical frame: the run is turned back at the end
    data = getattr(stream.tracker.likelihood, "data", stream.tracker.likelihood)
    cloud = stream.last_cloud  # the tracked person's points, as the filter saw them
    canonical = stream.initialisation.canonical_points(cloud)
    share, dist = skin_fit(stream.model, pos[None], [canonical], data.camera_centre, skin=data.skin,
                           head_extension=data.head_extension)
    track.inputs.append(cloud)
    track.theta.append(np.asarray(est.theta))
    track.positions.append(pos)
    track.ess.append(est.ess)
    track.loglik.append(est.log_likelihood)
    track.degenerate.append(est.degenerate)
    track.share.append(float(share[0]))
    track.dist.append(float(dist[0]))
    for k, v in {**est.timings, "wall": wall}.items():
        track.timings.setdefault(k, []).append(v)
    if progress is not None:
        recent = track.timings["wall"][-10:]
        progress(len(track.theta), len(recent) / sum(recent) if sum(recent) > 0 else float("inf"),
                 float(share[0]))


def _follow_meta(seen: int, track: _Track, stopped, skipped) -> dict:
    return {"frames_seen": seen, "frames_tracked": len(track.theta), "stopped": stopped,
            "left_out": list(skipped)}


def _prior_choice(stream, config, frame_time) -> tuple:
    """``(prior source, dynamics, regime or None)`` as :func:`~.points.tracker_from_points` chose them (the
    regime by the library's rule on the start's frames), for ``metrics.json``."""
    from ..priors.library.regimes import RegimeLibrary
    from .points import _library_and_dynamics

    library, dynamics = _library_and_dynamics(config, None, None, stream.initialisation, frame_time)
    source, chosen = getattr(library, "source", None), None
    if isinstance(library, RegimeLibrary) and library.choice != "mixture":
        chosen = dict(stream.initialisation.diagnostics["regime"])
        _, dynamics = library.select(chosen["regime"], dynamics)
        source = f"{source}: {chosen['regime']}"
        chosen["source"] = source
    return source, dynamics or "random-walk", chosen


def _result(stream, track: _Track, config, seed, name, source, frame_time, follow, warn=True):
    """The run so far as ``(TrackResult, Clip)``, laid out as :func:`~.points.track_points`'s: tracked in the
    canonical frame, then given in ``config.frame`` (:func:`~.frames.in_frame`: the clouds' own by default)."""
    from ..metrics import smoothness
    from .fit_measure import fit_summary
    from .frames import in_frame
    from .points import _canonical_clip
    from .run import TrackResult

    init, model = stream.initialisation, stream.model
    data = getattr(stream.tracker.likelihood, "data", stream.tracker.likelihood)
    centre = None if data.skin == "full" else init.rotation.T @ np.asarray(data.camera_centre, float)
    clip = _canonical_clip(init, track.inputs, centre, name=name, truth=None, frame_time=frame_time,
                           source=source, skin=data.skin, depth_noise=data.depth_noise or None)
    T = len(track.theta)
    theta = np.array(track.theta)
    pos = np.array(track.positions)
    fit = fit_summary(name, track.share, track.dist, warn=warn)
    walls = np.array(track.timings.get("wall", []))
    spf = float(walls.mean()) if len(walls) else 0.0
    stage = {k: np.array(v) for k, v in track.timings.items() if k != "wall"}
    prior_source, dynamics, regime = track.prior
    trunk = getattr(stream.tracker.likelihood, "trunk", None)
    d = init.diagnostics
    metrics = {
        "clip": name, "prior": config.prior, "particles": config.particles, "frames": T, "tracked_frames": T - 1,
        "seed": int(seed) if isinstance(seed, (int, np.integer)) else None,
        "error_m": None, "smoothness_m": smoothness(pos[1:, model.end_effectors]) if T > 1 else 0.0,
        "truth_smoothness_m": None, "max_frame_error_m": None,
        "seconds_per_frame": spf, "fps": 1.0 / spf if spf > 0 else float("inf"),
        "stage_ms": {k: 1e3 * float(v.mean()) for k, v in stage.items() if len(v)},
        "mean_ess": float(np.mean(track.ess)) if track.ess else None,
        "degenerate_frames": int(sum(track.degenerate)), "skin": data.skin, **fit["metrics"],
        "fit_residual_m": 0.0, "per_limb": {}, "config": asdict(config),
        "prior_source": prior_source, "dynamics": dynamics, "head_extension_m": data.head_extension,
        "depth_noise_per_m": data.depth_noise, "trunk_prior": trunk.describe() if trunk is not None else None,
        "initialisation": {
            "height_m": init.height, "measured_height_m": d["measured_height_m"],
            "heading_deg": float(np.rad2deg(init.heading)), "root_m": [float(x) for x in init.root],
            "up_axis": init.up_axis, "up_source": init.up_source, "floor_height_m": init.floor_height,
            "rotation": init.rotation.tolist(), "arm_factor": d["arm_factor"], "leg_factor": d["leg_factor"],
            "bone_factors": d.get("bone_factors"), "root_step_m": d.get("root_step_m"), "seconds": d["seconds"],
            "max_points": stream.max_points},
        "follow": follow,
    }
    if d.get("up_sense") is not None:
        metrics["initialisation"]["up_sense"] = d["up_sense"]
    if regime is not None:
        metrics["regime"] = regime
    if stream.people is not None:
        metrics["people"] = stream.people
    if stream.tracker.recovery is not None:  # how often the part-by-part search beat the best particle
        metrics["recovered_frames"] = int(stream.tracker.recovered)
    result = TrackResult(config=config, clip_name=name, seed=metrics["seed"], metrics=metrics, theta=theta,
                         positions=pos, truth=None, ess=np.array(track.ess, dtype=np.float64),
                         log_likelihood=np.array(track.loglik, dtype=np.float64), stage_seconds=stage,
                         error_per_frame=None, per_limb_error_per_frame={}, fit_share=fit["share"],
                         fit_distance=fit["distance"], lost=fit["lost"])
    return in_frame(result, clip, init.rotation, config.frame)  # the outputs' frame, as track_points gives them
