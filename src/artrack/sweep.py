"""Sweeps: the paper's comparison of the priors (Sec. 5, Figs. 4 and 6), on Dask.

A sweep runs the tracker for every clip × prior × particle count × trial and
measures E, S and the running time of each run. Three properties matter more
than speed:

* **Reproducible.** Every run's seed is a child of one root
  ``numpy.random.SeedSequence(seed)``, addressed by the run's *key* rather
  than by its position in a list: the child of run ``(clip, prior, N, trial)``
  is ``SeedSequence(seed, spawn_key=(0, h(clip), prior index, N, trial))`` —
  exactly what nested ``SeedSequence.spawn`` calls give for those indices —
  so a run's seed does not depend on which other runs exist, on the order
  the scheduler picks or on the number of workers. ``h`` is a fixed hash of
  the clip's name; the prior index is its place in
  :data:`artrack.experiment.PRIOR_NAMES`. The seed recorded in the CSV is an
  integer drawn from that child; ``run_tracking(clip, config, seed)`` with
  that integer repeats the run exactly.
* **Resumable.** Each finished run is one small JSON file
  ``DIR/runs/<clip>__<prior>__<particles>__<trial>.json``, written to a
  temporary file and moved into place with ``os.replace`` (atomic), by the
  client, so a killed worker or an interrupted sweep loses only the runs in
  flight and works with a remote cluster that does not share the disk. The
  settings that change results (clip file hashes, frames, points, seeds,
  ground truth, filter options, a hash of the code that shapes results) are
  fingerprinted in ``DIR/sweep.json``;
  rerunning into the same folder with other settings is an error rather than
  a mix. The grid itself (priors, particle counts, trials, clips) may grow
  between reruns: the seeds of the runs already done stay valid.
* **One task a run** on a ``dask.distributed`` cluster: an embedded
  ``LocalCluster`` (one single-threaded worker process a core, Numba limited
  to one thread a worker) or an existing scheduler. Each clip is prepared
  once in the client and broadcast to the workers.

Ground truth is the recorded motion (default) or, as in the paper, the
estimate of a 10,000-particle filter with the projected prior
(``ground_truth="pf"``); the prior's variances are learned from the recording
either way. :func:`write_report` states which, with the tables, the ordering
of the priors and a verdict on each of the paper's findings.
"""

from __future__ import annotations

import csv
import functools
import hashlib
import io
import json
import logging
import os
import time
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from ._files import atomic_path, write_text_atomic
from ._json import _default as _json_default
from ._version import __version__
from .experiment import PRIOR_NAMES, TrackConfig

__all__ = [
    "SweepSpec", "RunKey", "SweepOutcome", "CSV_COLUMNS", "METRICS", "GROUND_TRUTHS", "PAPER_PARTICLES",
    "run_seed", "tasks", "plan", "RunStore", "run_one", "pseudo_ground_truth", "open_client", "run_sweep",
    "read_results", "write_results_csv", "summarise", "orderings", "equal_compute", "findings",
    "write_report", "SweepSettingsError",
]

CSV_COLUMNS = ("clip", "prior", "particles", "trial", "seed", "error_m", "smoothness_m", "seconds_per_frame",
               "mean_ess")
METRICS = ("error_m", "smoothness_m", "seconds_per_frame", "mean_ess")
GROUND_TRUTHS = ("recorded", "pf")
PAPER_PARTICLES = (25, 50, 100, 250, 500, 1000, 1500)
FINGERPRINT_VERSION = 1
# "much smoother" (the paper's Fig. 4b) is read as at least this much lower S
MUCH_SMOOTHER = 0.20

log = logging.getLogger(__name__)


class SweepSettingsError(ValueError):
    """The output folder holds a sweep made with other settings."""


# --------------------------------------------------------------------------- specification
def _file_sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def clip_name(path: str | None) -> str:
    """The name a clip has in a sweep: the file's stem, or ``"default"`` for the built-in motion."""
    return "default" if path is None else Path(path).stem


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep runs: the grid and every setting that changes a result.

    ``clips`` are BVH paths (``None`` is the built-in motion); ``frames``
    ``None`` means whole clips. The filter options mirror
    :class:`artrack.experiment.TrackConfig`.
    """

    clips: tuple = (None,)
    priors: tuple = PRIOR_NAMES
    particles: tuple = PAPER_PARTICLES
    trials: int = 5
    frames: int | None = None
    points: int = 1000
    seed: int = 0
    sensor_seed: int = 0
    ground_truth: str = "recorded"
    gt_particles: int = 10000
    solver: str | None = None
    resampling: str = "systematic"
    ess_threshold: float = 1.0
    estimator: str = "angles"

    def __post_init__(self):
        clips = tuple(None if c is None else str(Path(c).expanduser().resolve()) for c in self.clips)
        if not clips:
            raise ValueError("a sweep needs at least one clip")
        names = [clip_name(c) for c in clips]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"clip names must be unique in a sweep (file stems); repeated: {', '.join(dup)}")
        for c in clips:
            if c is not None and not os.path.isfile(c):
                raise ValueError(f"clip file not found: {c}")
        priors = tuple(self.priors)
        bad = [p for p in priors if p not in PRIOR_NAMES]
        if bad or not priors:
            raise ValueError(f"priors must be among {', '.join(PRIOR_NAMES)}, got {', '.join(bad) or 'none'}")
        priors = tuple(p for p in PRIOR_NAMES if p in priors)   # canonical order, no repeats
        try:
            particles = tuple(sorted({int(n) for n in self.particles}))
        except (TypeError, ValueError):
            raise ValueError(f"particle counts must be integers, got {self.particles!r}") from None
        if not particles or any(n < 1 for n in particles) or any(int(n) != n for n in self.particles):
            raise ValueError(f"particle counts must be positive integers, got {self.particles!r}")
        if int(self.trials) != self.trials or self.trials < 1:
            raise ValueError(f"trials must be a positive integer, got {self.trials!r}")
        if self.frames is not None and (int(self.frames) != self.frames or self.frames < 2):
            raise ValueError(f"frames must be at least 2 (one given, one tracked), got {self.frames!r}")
        if int(self.points) != self.points or self.points < 1:
            raise ValueError(f"points must be a positive integer, got {self.points!r}")
        for name in ("seed", "sensor_seed"):
            v = getattr(self, name)
            if int(v) != v or v < 0:
                raise ValueError(f"{name} must be a non-negative integer, got {v!r}")
        if self.ground_truth not in GROUND_TRUTHS:
            raise ValueError(f"ground truth must be one of {', '.join(GROUND_TRUTHS)}, got {self.ground_truth!r}")
        if int(self.gt_particles) != self.gt_particles or self.gt_particles < 1:
            raise ValueError(f"gt_particles must be a positive integer, got {self.gt_particles!r}")
        object.__setattr__(self, "clips", clips)
        object.__setattr__(self, "priors", priors)
        object.__setattr__(self, "particles", particles)
        object.__setattr__(self, "trials", int(self.trials))
        object.__setattr__(self, "frames", None if self.frames is None else int(self.frames))
        # the filter options are checked here (by TrackConfig), not in the middle of the sweep
        self.track_config(priors[0], particles[0])

    @property
    def clip_names(self) -> tuple:
        return tuple(clip_name(c) for c in self.clips)

    def track_config(self, prior: str, particles: int) -> TrackConfig:
        return TrackConfig(prior=prior, particles=int(particles), solver=self.solver, resampling=self.resampling,
                           ess_threshold=self.ess_threshold, estimator=self.estimator)

    def gt_config(self) -> TrackConfig:
        return self.track_config("projected", self.gt_particles)

    def fingerprint(self) -> dict:
        """Every setting a result depends on, except the grid (which may grow between reruns)."""
        clips = {clip_name(c): ("builtin" if c is None else _file_sha256(c)) for c in self.clips}
        return {
            "version": FINGERPRINT_VERSION, "clips": clips, "frames": self.frames, "points": self.points,
            "seed": self.seed, "sensor_seed": self.sensor_seed, "ground_truth": self.ground_truth,
            "gt_particles": self.gt_particles if self.ground_truth == "pf" else None,
            "solver": self.solver, "resampling": self.resampling, "ess_threshold": float(self.ess_threshold),
            "estimator": self.estimator,
            # the code's own defaults that shape every run: a folder made by another
            # version, or with other likelihood settings, is not silently reused
            "artrack": __version__, "likelihood_sigma": TrackConfig.sigma, "likelihood_tau": TrackConfig.tau,
            # ... nor one made by edited code that kept the version number
            "code": code_fingerprint(),
        }


#: parts of the package that cannot change a run's numbers: the command line,
#: benchmarks, figures and renderings (edits there leave a sweep folder valid)
_PRESENTATION = ("cli.py", "outputs.py", "render.py", "commands/", "bench/", "plots_")


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """A hash (16 hex digits) of the package's source that shapes a run's results.

    Every ``.py`` file of the installed ``artrack`` package except the
    presentation layer (:data:`_PRESENTATION`), by relative path and content.
    """
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if any(rel.startswith(p) for p in _PRESENTATION):
            continue
        h.update(rel.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


@dataclass(frozen=True, order=True)
class RunKey:
    """One run of a sweep."""

    clip: str
    prior: str
    particles: int
    trial: int

    @property
    def filename(self) -> str:
        return f"{self.clip}__{self.prior}__{self.particles}__{self.trial}.json"

    @property
    def label(self) -> str:
        return f"{self.clip} {self.prior} N={self.particles} trial {self.trial}"


def _clip_index(name: str) -> int:
    # a fixed 32-bit hash of the name: the clip's place among the root's children
    return int.from_bytes(hashlib.sha256(name.encode("utf-8")).digest()[:4], "big")


def _seed_int(seq: np.random.SeedSequence) -> int:
    hi, lo = (int(x) for x in seq.generate_state(2, np.uint32))
    return ((hi << 32) | lo) & (2 ** 63 - 1)


def run_seed(root_seed: int, key: RunKey) -> int:
    """The integer seed of ``key``'s run: a function of the key and the root seed alone."""
    seq = np.random.SeedSequence(int(root_seed), spawn_key=(0, _clip_index(key.clip),
                                                            PRIOR_NAMES.index(key.prior), int(key.particles),
                                                            int(key.trial)))
    return _seed_int(seq)


def gt_seed(root_seed: int, clip: str, particles: int) -> int:
    """The seed of the pseudo-ground-truth filter of ``clip`` (its own branch of the root)."""
    return _seed_int(np.random.SeedSequence(int(root_seed), spawn_key=(1, _clip_index(clip), int(particles))))


def tasks(spec: SweepSpec) -> list[RunKey]:
    """Every run of the grid, in the canonical order (clips as given, priors, particles, trials)."""
    return [RunKey(c, p, n, t) for c in spec.clip_names for p in spec.priors for n in spec.particles
            for t in range(spec.trials)]


def _sort_key(spec: SweepSpec):
    order = {c: i for i, c in enumerate(spec.clip_names)}
    return lambda r: (order.get(r["clip"], len(order)), r["clip"], PRIOR_NAMES.index(r["prior"]),
                      int(r["particles"]), int(r["trial"]))


# --------------------------------------------------------------------------- the store on disk
def _atomic_write(path: Path, text: str) -> None:
    # durable: a resumed sweep trusts every run file it finds
    write_text_atomic(path, text, durable=True)


def _dumps(obj) -> str:
    # NaN stays NaN here (Python's json reads it back), unlike artrack._json.dumps
    return json.dumps(obj, indent=1, default=_json_default) + "\n"


class RunStore:
    """The sweep's folder: ``sweep.json``, ``runs/*.json``, per-clip ``<clip>/clip.json``."""

    def __init__(self, out):
        self.out = Path(out)
        self.runs = self.out / "runs"

    @property
    def settings_path(self) -> Path:
        return self.out / "sweep.json"

    def clip_dir(self, clip: str) -> Path:
        return self.out / clip

    def check(self, fingerprint: dict) -> dict:
        """The stored fingerprint (``{}`` for a new folder); :class:`SweepSettingsError` when the folder
        holds a sweep with other settings."""
        if not self.settings_path.exists():
            return {}
        try:
            stored = json.loads(self.settings_path.read_text())["fingerprint"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise SweepSettingsError(f"{self.settings_path} is unreadable ({exc}); use another output "
                                     f"folder or remove it") from None
        stored_clips = stored.get("clips", {})
        diffs = [f"{k}: {stored.get(k)!r} there, {v!r} now" for k, v in fingerprint.items()
                 if k != "clips" and stored.get(k) != v]
        diffs += [f"clip {c}: file changed (sha256 {stored_clips[c][:12]}… there, {h[:12]}… now)"
                  for c, h in fingerprint["clips"].items() if c in stored_clips and stored_clips[c] != h]
        if diffs:
            raise SweepSettingsError(f"{self.out} holds a sweep made with other settings ("
                                     + "; ".join(diffs) + "); rerun with the same settings to resume, "
                                     "or choose another --out")
        return stored

    def init(self, spec: SweepSpec, fingerprint: dict | None = None) -> dict:
        """Check the folder against ``spec`` (its ``fingerprint()`` unless given) and record the settings."""
        fp = spec.fingerprint() if fingerprint is None else fingerprint
        stored_clips = self.check(fp).get("clips", {})
        merged = dict(fp)
        merged["clips"] = {**stored_clips, **fp["clips"]}
        self.runs.mkdir(parents=True, exist_ok=True)
        grid = {"clips": list(spec.clips), "priors": list(spec.priors), "particles": list(spec.particles),
                "trials": spec.trials}
        _atomic_write(self.settings_path, _dumps({"fingerprint": merged, "last_grid": grid}))
        return merged

    def path(self, key: RunKey) -> Path:
        return self.runs / key.filename

    def load(self, key: RunKey) -> dict | None:
        try:
            row = json.loads(self.path(key).read_text())
        except (OSError, ValueError):
            return None
        if not isinstance(row, dict) or any(c not in row for c in CSV_COLUMNS):
            return None
        return row

    def done(self, key: RunKey) -> bool:
        return self.load(key) is not None

    def save(self, row: dict) -> None:
        key = RunKey(row["clip"], row["prior"], int(row["particles"]), int(row["trial"]))
        _atomic_write(self.path(key), _dumps(row))

    def load_clip_info(self, clip: str) -> dict | None:
        try:
            return json.loads((self.clip_dir(clip) / "clip.json").read_text())
        except (OSError, ValueError):
            return None

    def save_clip_info(self, clip: str, info: dict) -> None:
        _atomic_write(self.clip_dir(clip) / "clip.json", _dumps(info))

    def pseudo_truth_path(self, clip: str) -> Path:
        return self.clip_dir(clip) / "pseudo_truth.npy"

    def load_pseudo_truth(self, clip: str):
        info = self.load_clip_info(clip) or {}
        p = self.pseudo_truth_path(clip)
        if "pseudo_truth" not in info or not p.exists():
            return None
        return np.load(p), info["pseudo_truth"]

    def save_pseudo_truth(self, clip: str, truth: np.ndarray, stats: dict) -> None:
        with atomic_path(self.pseudo_truth_path(clip), durable=True) as tmp:
            np.save(tmp, np.asarray(truth))
        info = self.load_clip_info(clip) or {}
        info["pseudo_truth"] = stats
        self.save_clip_info(clip, info)


def plan(spec: SweepSpec, out) -> list[tuple[RunKey, int, bool]]:
    """``(key, seed, done)`` of every run of the grid; reads ``out`` but writes nothing."""
    store = RunStore(out)
    if store.out.exists():
        store.check(spec.fingerprint())
    return [(k, run_seed(spec.seed, k), store.done(k)) for k in tasks(spec)]


# --------------------------------------------------------------------------- work on the workers
_WARM: set = set()


def _warm_up(clip, spec: SweepSpec, track_fn) -> None:
    """Compile/load the Numba kernels before the first timed run of this process (once a clip)."""
    if clip.name in _WARM:
        return
    short = replace(clip, theta=clip.theta[:3], truth=clip.truth[:3], points=list(clip.points[:3]))
    for prior in spec.priors:
        track_fn(short, spec.track_config(prior, 4), 0, learn_from=clip)
    _WARM.add(clip.name)


def pseudo_ground_truth(clip, spec: SweepSpec, track_fn: Callable | None = None):
    """The paper's pseudo-ground-truth: a ``spec.gt_particles`` filter with the projected prior.

    Returns ``(truth (T, L, 3), stats)``; row 0 is the given initial pose, and
    ``stats`` holds the filter's own E and S against the recording.
    """
    if track_fn is None:
        from .experiment import run_tracking as track_fn
    _warm_up(clip, spec, track_fn)
    seed = gt_seed(spec.seed, clip.name, spec.gt_particles)
    res = track_fn(clip, spec.gt_config(), seed)
    m = res.metrics
    stats = {"particles": spec.gt_particles, "prior": "projected", "seed": seed,
             "error_m": float(m["error_m"]), "smoothness_m": float(m["smoothness_m"]),
             "seconds_per_frame": float(m["seconds_per_frame"]), "mean_ess": float(m["mean_ess"])}
    # C order, as it will be when read back from the cache (pseudo_truth.npy)
    truth = np.ascontiguousarray(np.asarray(res.positions)[:, clip.model.end_effectors])
    return truth, stats


def run_one(clip, key: RunKey, spec: SweepSpec, pseudo=None, track_fn: Callable | None = None) -> dict:
    """One run of the grid (a Dask task): track ``clip`` and return its row (plus a few extras).

    ``pseudo`` is ``(truth, stats)`` from :func:`pseudo_ground_truth` when the
    ground truth is the pseudo one: the metrics are then measured against it,
    while the prior's variances are still learned from the recording.
    ``track_fn`` replaces :func:`artrack.experiment.run_tracking` (tests only).
    """
    if track_fn is None:
        from .experiment import run_tracking as track_fn
    _warm_up(clip, spec, track_fn)
    seed = run_seed(spec.seed, key)
    target = clip if pseudo is None else replace(clip, truth=np.asarray(pseudo[0]))
    res = track_fn(target, spec.track_config(key.prior, key.particles), seed,
                   learn_from=None if pseudo is None else clip)
    m = res.metrics
    row = {"clip": key.clip, "prior": key.prior, "particles": int(key.particles), "trial": int(key.trial),
           "seed": seed}
    for c in METRICS:
        row[c] = float(m[c])
    for extra in ("frames", "tracked_frames", "truth_smoothness_m", "max_frame_error_m", "fps",
                  "degenerate_frames", "fit_residual_m", "per_limb", "stage_ms"):
        if extra in m:
            row[extra] = m[extra]
    row["ground_truth"] = spec.ground_truth
    return row


# --------------------------------------------------------------------------- Dask
def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


@contextmanager
def open_client(scheduler: str | None = None, n_workers: int | None = None):
    """A ``distributed.Client``: on ``scheduler`` (``tcp://host:port``), or on an embedded LocalCluster.

    The LocalCluster has ``n_workers`` (default: one a core) single-threaded
    worker processes with ``NUMBA_NUM_THREADS=1``, so the Numba kernels of
    parallel runs do not oversubscribe the cores. Both are closed on exit.
    """
    from distributed import Client, LocalCluster

    if scheduler:
        client = Client(scheduler, timeout="30s")
        try:
            yield client
        finally:
            client.close()
        return
    n = _cores() if n_workers is None else int(n_workers)
    if n < 1:
        raise ValueError(f"workers must be a positive integer, got {n_workers!r}")
    env = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1"}
    # ":0": the dashboard on any free port (the default 8787 may be taken by another cluster)
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                           silence_logs=logging.ERROR, env=env)
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


@dataclass
class SweepOutcome:
    """What :func:`run_sweep` did."""

    out: Path
    total: int                 # runs in the grid
    done: int                  # runs of the grid with a result on disk now
    ran: int                   # runs finished by this call
    skipped: int               # runs already done before this call
    failures: list = field(default_factory=list)  # (RunKey or "gt:<clip>", message)
    seconds: float = 0.0

    @property
    def complete(self) -> bool:
        return self.done == self.total


def _prepare(spec: SweepSpec, path: str | None):
    from .experiment import prepare_clip

    return prepare_clip(path, spec.frames, points=spec.points, sensor_seed=spec.sensor_seed)


def _clip_info(clip, spec: SweepSpec, path) -> dict:
    from .metrics import smoothness

    return {"name": clip.name, "source": path, "frames": int(clip.n_frames), "tracked_frames": int(clip.n_frames - 1),
            "frame_time": float(clip.frame_time), "fit_residual_m": float(clip.fit_residual_m),
            "end_effectors": list(clip.model.end_effector_names),
            "truth_smoothness_m": smoothness(clip.truth[1:]), "points": spec.points}


def run_sweep(spec: SweepSpec, out, *, scheduler: str | None = None, n_workers: int | None = None,
              limit: int | None = None, progress: Callable | None = None, track_fn: Callable | None = None,
              merge_every: int = 10, on_status: Callable | None = None) -> SweepOutcome:
    """Run what is not done yet of ``spec``'s grid into ``out``; write ``results.csv`` and ``report.md``.

    Parameters
    ----------
    scheduler : address of a running Dask scheduler; None starts a LocalCluster
    n_workers : LocalCluster size (default one a core)
    limit : run at most this many of the pending runs (then stop, as if interrupted)
    progress : ``progress(done_now, pending_total, row)`` after each finished run
        (also called once with ``row=None`` before the first)
    track_fn : replaces :func:`artrack.experiment.run_tracking` (tests of the
        resume machinery only; must be importable by the workers)
    merge_every : rebuild ``results.csv`` after this many finished runs
    on_status : ``on_status(message)`` for stage messages (preparing a clip …)

    A ``KeyboardInterrupt`` cancels the runs in flight, keeps every finished
    run file, rewrites the CSV and report from them, and is raised again.
    Runs that raise are reported in ``failures`` (no file: a rerun retries them).
    """
    t_start = time.perf_counter()
    say = on_status or (lambda msg: None)
    store = RunStore(out)
    fingerprint = spec.fingerprint()  # hashes every clip file: once a sweep
    store.init(spec, fingerprint)
    keys = tasks(spec)
    pending = [k for k in keys if not store.done(k)]
    skipped = len(keys) - len(pending)
    if limit is not None:
        if int(limit) < 0:
            raise ValueError(f"limit must be non-negative, got {limit}")
        pending = pending[:int(limit)]
    by_clip = {c: [k for k in pending if k.clip == c] for c in spec.clip_names}
    paths = dict(zip(spec.clip_names, spec.clips))
    outcome = SweepOutcome(out=store.out, total=len(keys), done=skipped, ran=0, skipped=skipped)
    if progress is not None:
        progress(0, len(pending), None)
    if pending:
        _execute(spec, fingerprint, store, by_clip, paths, pending, scheduler, n_workers, progress, track_fn,
                 merge_every, say, outcome)
    outcome.done = len(write_outputs(spec, store.out))
    outcome.seconds = time.perf_counter() - t_start
    return outcome


#: how many times a run whose result was lost with a dead worker is submitted again
MAX_RESUBMITS = 3


def _execute(spec, fingerprint, store, by_clip, paths, pending, scheduler, n_workers, progress, track_fn,
             merge_every, say, outcome):
    from distributed import as_completed
    from distributed.client import CancelledError

    token = hashlib.sha256(json.dumps(fingerprint, sort_keys=True).encode()).hexdigest()[:10]
    with open_client(scheduler, n_workers) as client:
        futures = {}  # future -> RunKey, or ("gt", clip name) for a pseudo-ground-truth task
        finished = 0
        ac = as_completed()
        try:
            # every clip is prepared before the first run starts, so the client's
            # work does not steal a core from timed runs
            clips = {}
            for clip_name_, keys in by_clip.items():
                if not keys:
                    continue
                say(f"preparing {clip_name_} …")
                clip = _prepare(spec, paths[clip_name_])
                info = store.load_clip_info(clip_name_) or {}
                info.update(_clip_info(clip, spec, paths[clip_name_]))
                store.save_clip_info(clip_name_, info)
                clips[clip_name_] = clip
            inputs = {}  # clip -> [clip future, pseudo-truth future or None]
            attempts = {}  # RunKey or ("gt", clip) -> times submitted again

            def held(f) -> bool:
                """Whether scattered data still lives on some worker (it dies with the last copy)."""
                return f.status == "finished" and bool(client.who_has([f]).get(f.key))

            def scatter_one(value):
                # in a list: scattering a tuple itself would give a tuple of futures
                return client.scatter([value], broadcast=True, hash=False)[0]

            def submit_gt(name, suffix=""):
                f = client.submit(pseudo_ground_truth, inputs[name][0], spec, track_fn,
                                  key=f"gt-{token}-{name}{suffix}", priority=10)
                futures[f] = ("gt", name)
                ac.add(f)
                inputs[name][1] = f

            def provide_pseudo(name, suffix="", announce=False):
                """The clip's pseudo-truth to the workers: its cached copy, or a filter started for it."""
                cached = store.load_pseudo_truth(name)
                if cached is not None:
                    inputs[name][1] = scatter_one(cached)
                    return
                if announce:
                    say(f"{name}: pseudo-ground-truth filter with {spec.gt_particles} particles "
                        f"(projected prior) …")
                submit_gt(name, suffix)

            def scatter_inputs(name, suffix="", announce=False):
                """Send a clip to every worker, and its pseudo-truth (``provide_pseudo``) with ``--ground-truth pf``."""
                inputs[name] = [scatter_one(clips[name]), None]
                if spec.ground_truth == "pf":
                    provide_pseudo(name, suffix, announce)

            def rescatter_if_lost(name, suffix) -> bool:
                """Scatter a clip again when the workers that held it all died; whether it had to."""
                if held(inputs[name][0]):
                    return False
                say(f"{name}: the workers holding the clip died; sending it again")
                scatter_inputs(name, suffix)  # and its pseudo-truth, or the filter for it
                return True

            def revive_inputs(name, suffix):
                """Before a run is resubmitted: its clip, and its pseudo-truth if that died too."""
                pseudo_f = inputs[name][1]
                if not rescatter_if_lost(name, suffix) and pseudo_f is not None \
                        and pseudo_f.status in ("lost", "cancelled"):
                    provide_pseudo(name, suffix)

            def submit(k, suffix=""):
                clip_f, pseudo_f = inputs[k.clip]
                f = client.submit(run_one, clip_f, k, spec, pseudo_f, track_fn, retries=1,
                                  key=f"run-{token}-{k.clip}-{k.prior}-{k.particles}-{k.trial}{suffix}")
                futures[f] = k
                ac.add(f)

            def resubmit(what, dead) -> bool:
                """Run a task again whose result died with a worker; False once it has been tried enough."""
                if isinstance(what, tuple):
                    current = inputs[what[1]][1]
                    if current is not None and current.key != dead.key and current.status != "error":
                        return True  # started again already, when a run that needed it was resubmitted
                if attempts.get(what, 0) >= MAX_RESUBMITS:
                    return False
                attempts[what] = attempts.get(what, 0) + 1
                suffix = f"-again{attempts[what]}"
                if isinstance(what, RunKey):
                    revive_inputs(what.clip, suffix)
                    submit(what, suffix)
                elif not rescatter_if_lost(what[1], suffix):
                    submit_gt(what[1], suffix)
                return True

            for clip_name_ in clips:
                scatter_inputs(clip_name_, announce=True)
                for k in by_clip[clip_name_]:
                    submit(k)
            say(f"running {len(pending)} runs on {len(client.scheduler_info()['workers'])} workers …")
            for fut in ac:
                what = futures.pop(fut)
                result = None
                if fut.status == "finished":
                    try:
                        result = fut.result()
                    except CancelledError:
                        # finished, but its worker died before the result was fetched
                        pass
                if result is None and fut.status != "error" and resubmit(what, fut):
                    # lost or cancelled with a dead worker (or the inputs it needed):
                    # run it again rather than report a failure
                    fut.release()
                    continue
                if result is None:
                    exc = fut.exception() if fut.status == "error" else fut.status
                    outcome.failures.append((what if isinstance(what, RunKey) else f"gt:{what[1]}",
                                             f"{type(exc).__name__}: {exc}"))
                    if isinstance(what, RunKey):
                        finished += 1
                        if progress is not None:
                            progress(finished, len(pending), None)
                    fut.release()
                    continue
                if isinstance(what, tuple):
                    store.save_pseudo_truth(what[1], result[0], result[1])
                    continue
                store.save(result)
                fut.release()
                finished += 1
                outcome.ran += 1
                if progress is not None:
                    progress(finished, len(pending), result)
                if merge_every and outcome.ran % merge_every == 0:
                    write_results_csv(spec, store.out)
        except KeyboardInterrupt:
            client.cancel(list(futures))
            write_outputs(spec, store.out)
            raise


# --------------------------------------------------------------------------- results
def read_results(spec: SweepSpec, out) -> list[dict]:
    """Rows (with extras) of the grid's finished runs, in canonical order."""
    store = RunStore(out)
    rows = [r for r in (store.load(k) for k in tasks(spec)) if r is not None]
    return sorted(rows, key=_sort_key(spec))


def _fmt_csv(v) -> str:
    if isinstance(v, float):
        return repr(v)  # shortest round-trip form: the CSV holds the exact value
    return str(v)


def write_results_csv(spec: SweepSpec, out, rows: list[dict] | None = None) -> Path:
    """Rebuild ``out/results.csv`` from the run files (``rows``: :func:`read_results`, if already read)."""
    if rows is None:
        rows = read_results(spec, out)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for r in rows:
        w.writerow([_fmt_csv(r[c]) for c in CSV_COLUMNS])
    path = Path(out) / "results.csv"
    write_text_atomic(path, buf.getvalue())  # derived from the run files: no fsync needed
    return path


def write_outputs(spec: SweepSpec, out) -> list[dict]:
    """``results.csv`` and ``report.md`` from the run files, read once; returns their rows
    (figures: :mod:`artrack.plots_sweep`)."""
    rows = read_results(spec, out)
    write_results_csv(spec, out, rows)
    write_report(spec, out, rows)
    return rows


def summarise(rows: list[dict]) -> dict:
    """``{clip: {prior: {particles: {metric: (mean, sd, n)}}}}``; sd over trials (ddof 1, 0 for one trial)."""
    groups: dict = {}
    for r in rows:
        groups.setdefault(r["clip"], {}).setdefault(r["prior"], {}).setdefault(int(r["particles"]), []).append(r)
    out: dict = {}
    for clip, by_prior in groups.items():
        out[clip] = {}
        for prior in [p for p in PRIOR_NAMES if p in by_prior]:
            out[clip][prior] = {}
            for n in sorted(by_prior[prior]):
                rs = by_prior[prior][n]
                out[clip][prior][n] = {}
                for m in METRICS:
                    v = np.array([float(r[m]) for r in rs])
                    sd = float(v.std(ddof=1)) if len(v) > 1 else 0.0
                    out[clip][prior][n][m] = (float(v.mean()), sd, len(v))
    return out


def _order(values: dict) -> str:
    """'a < b < c' by increasing value ('=' for exact ties)."""
    items = sorted(values.items(), key=lambda kv: (kv[1], PRIOR_NAMES.index(kv[0])))
    s = items[0][0]
    for (_, v0), (p, v) in zip(items, items[1:]):
        s += (" = " if v == v0 else " < ") + p
    return s


def orderings(summary_clip: dict, metric: str = "error_m") -> dict:
    """``{particles: 'projected < tangent < angular'}`` by mean ``metric``, where every prior has runs."""
    priors = list(summary_clip)
    counts = sorted(set.intersection(*(set(summary_clip[p]) for p in priors))) if priors else []
    return {n: _order({p: summary_clip[p][n][metric][0] for p in priors}) for n in counts}


def equal_compute(summary_clip: dict, n_budgets: int = 4) -> dict:
    """Error of each prior at equal running time.

    Each prior's mean error is interpolated linearly in log(seconds per frame)
    between its particle counts, at ``n_budgets`` budgets spaced
    geometrically over the range of times every prior covers. Returns
    ``{"budgets": [...], "error": {prior: [...]}, "overlap": bool}``; with no
    common range, the budgets are each prior's measured times and a prior's
    entry is its best error among runs at or under the budget (None: no run
    that fast).
    """
    priors = list(summary_clip)
    curves = {}
    for p in priors:
        pts = sorted((summary_clip[p][n]["seconds_per_frame"][0], summary_clip[p][n]["error_m"][0])
                     for n in summary_clip[p])
        curves[p] = (np.array([t for t, _ in pts]), np.array([e for _, e in pts]))
    if not curves:
        return {"budgets": [], "error": {}, "overlap": False}
    lo = max(float(t.min()) for t, _ in curves.values())
    hi = min(float(t.max()) for t, _ in curves.values())
    if lo < hi and all(len(t) > 1 for t, _ in curves.values()):
        budgets = np.geomspace(lo, hi, n_budgets)
        err = {p: [float(np.interp(np.log(b), np.log(t), e)) for b in budgets] for p, (t, e) in curves.items()}
        return {"budgets": [float(b) for b in budgets], "error": err, "overlap": True}
    budgets = sorted({float(x) for t, _ in curves.values() for x in t})
    err = {}
    for p, (t, e) in curves.items():
        err[p] = [float(e[t <= b + 1e-15].min()) if np.any(t <= b + 1e-15) else None for b in budgets]
    return {"budgets": budgets, "error": err, "overlap": False}


def _mm(v: float) -> str:
    return f"{1e3 * v:.1f} mm"


def findings(summary_clip: dict) -> list[tuple[str, bool | None, str]]:
    """The paper's findings, checked on one clip: ``(finding, agrees, evidence)``; agrees None = not assessable."""
    out = []
    have = set(summary_clip)
    counts = sorted(set.intersection(*(set(summary_clip[p]) for p in have))) if have else []

    def mean(p, n, m):
        return summary_clip[p][n][m][0]

    f1 = "Error: projected < tangent < angular at every particle count (Figs. 4a, 6a)"
    if have >= set(PRIOR_NAMES) and counts:
        ok = [n for n in counts if mean("projected", n, "error_m") < mean("tangent", n, "error_m")
              < mean("angular", n, "error_m")]
        bad = [n for n in counts if n not in ok]
        ev = f"holds at {len(ok)} of {len(counts)} particle counts"
        if bad:
            ev += "; not at " + "; ".join(
                f"N={n} (" + ", ".join(f"{p} {_mm(mean(p, n, 'error_m'))}" for p in PRIOR_NAMES) + ": "
                + orderings(summary_clip)[n] + ")" for n in bad)
        pt = [mean("tangent", n, "error_m") - mean("projected", n, "error_m") for n in counts]
        ta = [mean("angular", n, "error_m") - mean("tangent", n, "error_m") for n in counts]
        ev += (f". Margins: tangent − projected {_mm(min(pt))} to {_mm(max(pt))}; "
               f"angular − tangent {_mm(min(ta))} to {_mm(max(ta))}")
        out.append((f1, not bad, ev))
    else:
        out.append((f1, None, "needs all three priors"))

    f2 = (f"Smoothness: both spatial priors much smoother than the angular prior (Figs. 4b, 6b; "
          f"'much' read as S at least {MUCH_SMOOTHER:.0%} lower at every particle count)")
    spatial = [p for p in ("projected", "tangent") if p in have]
    if "angular" in have and len(spatial) == 2 and counts:
        ratios = {p: [mean(p, n, "smoothness_m") / mean("angular", n, "smoothness_m") for n in counts]
                  for p in spatial}
        smoother = all(r < 1 for rs in ratios.values() for r in rs)
        much = all(r <= 1 - MUCH_SMOOTHER for rs in ratios.values() for r in rs)
        ev = "; ".join(f"S({p}) / S(angular) = {min(rs):.2f} to {max(rs):.2f}" for p, rs in ratios.items())
        ev += (" — smoother at every count" if smoother else " — not smoother at every count")
        if smoother and not much:
            ev += f", but not by {MUCH_SMOOTHER:.0%} everywhere"
        n0, n1 = counts[0], counts[-1]
        ev += (f". At N={n0}: " + ", ".join(f"{p} {_mm(mean(p, n0, 'smoothness_m'))}" for p in PRIOR_NAMES)
               + f"; at N={n1}: " + ", ".join(f"{p} {_mm(mean(p, n1, 'smoothness_m'))}" for p in PRIOR_NAMES))
        out.append((f2, much, ev))
    else:
        out.append((f2, None, "needs all three priors"))

    f3 = "Fixed compute budget: the projected prior gives the lowest error (Figs. 4c, 6c with 4a, 6a)"
    if have >= set(PRIOR_NAMES) and counts:
        eq = equal_compute(summary_clip)
        wins, rows = 0, []
        usable = 0
        for i, b in enumerate(eq["budgets"]):
            vals = {p: eq["error"][p][i] for p in PRIOR_NAMES if eq["error"][p][i] is not None}
            if len(vals) < 2:
                continue
            usable += 1
            best = min(vals, key=vals.get)
            wins += best == "projected"
            rows.append(f"{1e3 * b:.3g} ms/frame: best {best} ("
                        + ", ".join(f"{p} {_mm(v)}" for p, v in vals.items()) + ")")
        how = ("interpolated in log time over the common range" if eq["overlap"]
               else "best run within each budget (the priors' time ranges do not overlap)")
        ev = f"projected best at {wins} of {usable} budgets, {how}: " + "; ".join(rows)
        out.append((f3, (wins == usable and usable > 0) if usable else None, ev))
    else:
        out.append((f3, None, "needs all three priors"))

    f4 = ("Running time: projected only slightly more expensive than angular, tangent more expensive than "
          "both (Figs. 4c, 6c)")
    if have >= set(PRIOR_NAMES) and counts:
        r_pa = [mean("projected", n, "seconds_per_frame") / mean("angular", n, "seconds_per_frame") for n in counts]
        r_ta = [mean("tangent", n, "seconds_per_frame") / mean("angular", n, "seconds_per_frame") for n in counts]
        r_tp = [mean("tangent", n, "seconds_per_frame") / mean("projected", n, "seconds_per_frame") for n in counts]
        ok = all(1.0 <= r for r in r_pa) and all(r < 1.5 for r in r_pa) and all(r > 1.0 for r in r_tp)
        ev = (f"time(projected)/time(angular) = {min(r_pa):.2f} to {max(r_pa):.2f}; "
              f"time(tangent)/time(angular) = {min(r_ta):.2f} to {max(r_ta):.2f}; "
              f"time(tangent)/time(projected) = {min(r_tp):.2f} to {max(r_tp):.2f} "
              f"('slightly' read as at most 1.5×)")
        out.append((f4, ok, ev))
    else:
        out.append((f4, None, "needs all three priors"))
    return out


_METRIC_TITLES = {"error_m": ("Error E (Eq. 10), metres", 4), "smoothness_m": ("Smoothness S (Eq. 11), metres", 4),
                  "seconds_per_frame": ("Running time, seconds per frame", 4), "mean_ess": ("Mean effective sample size", 1)}


def _fmt(v: float, digits: int, metric: str) -> str:
    if metric == "seconds_per_frame":
        return f"{v:.4g}"
    return f"{v:.{digits}f}"


def write_report(spec: SweepSpec, out, rows: list[dict] | None = None) -> Path:
    """``out/report.md``: settings, ground truth, per clip the tables, orderings, equal compute and findings
    (``rows``: :func:`read_results`, if already read)."""
    store = RunStore(out)
    if rows is None:
        rows = read_results(spec, out)
    summary = summarise(rows)
    n_total = len(tasks(spec))
    L = ["# Comparison of the priors (Hauberg, Sommer & Pedersen, ECCV 2010, Sec. 5, Figs. 4 and 6)", ""]
    if spec.ground_truth == "recorded":
        gt = ("**Ground truth: the recorded motion capture** — the recording's end-effector positions "
              "(not the paper's pseudo-ground-truth).")
    else:
        gt = (f"**Ground truth: a {spec.gt_particles}-particle filter with the projected prior** (the paper's "
              f"pseudo-ground-truth); its own error against the recording is given per clip.")
    frames = "whole clips" if spec.frames is None else f"first {spec.frames} frames"
    L += [gt, "",
          f"Settings: priors {', '.join(spec.priors)}; particles {', '.join(map(str, spec.particles))}; "
          f"{spec.trials} trials; {frames}; {spec.points} points a frame; root seed {spec.seed}; sensor seed "
          f"{spec.sensor_seed}; resampling {spec.resampling} (ESS threshold {spec.ess_threshold}); estimator "
          f"{spec.estimator}; solver {spec.solver or 'default'}. Variances of each prior learned from the "
          f"clip's recorded motion. E and S over the tracked frames (the given first frame excluded). "
          f"Mean ± sd over trials (sd with ddof 1).", "",
          f"Runs: {len(rows)} of {n_total} done." + ("" if len(rows) == n_total else
                                                      " **The sweep is incomplete: rerun the command to finish.**"),
          ""]
    verdicts = {c: findings(summary[c]) for c in spec.clip_names if c in summary}
    if verdicts:
        names = list(verdicts)
        L += ["## Summary of the paper's findings", "", "| finding | " + " | ".join(names) + " |",
              "|---|" + "---|" * len(names)]
        word = {True: "agrees", False: "does not agree", None: "not assessed"}
        for i, (text, _, _) in enumerate(verdicts[names[0]]):
            L.append(f"| {text} | " + " | ".join(word[verdicts[c][i][1]] for c in names) + " |")
        L += ["", "Details, with the numbers, under each clip.", ""]
    for clip in spec.clip_names:
        L += [f"## {clip}", ""]
        info = store.load_clip_info(clip) or {}
        if info:
            L.append(f"{info.get('frames')} frames ({info.get('tracked_frames')} tracked) at "
                     f"{1 / info['frame_time']:.0f} Hz; tracking model fitted to the recording with mean "
                     f"end-effector residual {_mm(info.get('fit_residual_m', float('nan')))}; the recording's "
                     f"own S = {_mm(info.get('truth_smoothness_m', float('nan')))}.")
            pt = info.get("pseudo_truth")
            if spec.ground_truth == "pf" and pt:
                L.append(f"Pseudo-ground-truth ({pt['particles']} particles, projected prior, seed {pt['seed']}): "
                         f"error against the recording E = {pt['error_m']:.4f} m ({_mm(pt['error_m'])}), "
                         f"S = {pt['smoothness_m']:.4f} m, {pt['seconds_per_frame']:.3g} s/frame.")
            L.append("")
        if clip not in summary:
            L += ["No finished runs yet.", ""]
            continue
        sc = summary[clip]
        priors = list(sc)
        L += [f"![Fig. 4 for {clip}]({clip}/fig4.png)", ""]
        for m in METRICS:
            title, digits = _METRIC_TITLES[m]
            L += [f"### {title}", "", "| particles | " + " | ".join(priors) + " |",
                  "|---:|" + "---:|" * len(priors)]
            for n in sorted(set().union(*(sc[p].keys() for p in priors))):
                cells = []
                for p in priors:
                    if n in sc[p]:
                        mu, sd, k = sc[p][n][m]
                        cells.append(f"{_fmt(mu, digits, m)} ± {_fmt(sd, digits, m)}"
                                     + ("" if k == spec.trials else f" (n={k})"))
                    else:
                        cells.append("—")
                L.append(f"| {n} | " + " | ".join(cells) + " |")
            L.append("")
        if len(priors) > 1:
            oe, os_, ot = orderings(sc, "error_m"), orderings(sc, "smoothness_m"), orderings(sc, "seconds_per_frame")
            L += ["### Ordering of the priors (by mean; lowest first)", "",
                  "| particles | error E | smoothness S | time |", "|---:|---|---|---|"]
            for n in oe:
                L.append(f"| {n} | {oe[n]} | {os_[n]} | {ot[n]} |")
            L.append("")
            eq = equal_compute(sc)
            if eq["budgets"]:
                L += ["### Error at equal compute", "",
                      ("Mean error interpolated linearly in log(time) between particle counts, at budgets "
                       "spaced over the time range every prior covers." if eq["overlap"] else
                       "The priors' time ranges do not overlap: each entry is the prior's best mean error "
                       "among particle counts at or under the budget (— : none that fast)."), "",
                      "| budget (ms/frame) | " + " | ".join(priors) + " | lowest |", "|---:|" + "---:|" * len(priors) + "---|"]
                for i, b in enumerate(eq["budgets"]):
                    vals = {p: eq["error"][p][i] for p in priors}
                    ok = {p: v for p, v in vals.items() if v is not None}
                    best = min(ok, key=ok.get) if ok else "—"
                    L.append(f"| {1e3 * b:.3g} | " + " | ".join("—" if v is None else f"{v:.4f}" for v in vals.values())
                             + f" | {best} |")
                L.append("")
        L += ["### The paper's findings on this clip", ""]
        for text, agrees, ev in verdicts[clip]:
            verdict = {True: "**agrees**", False: "**does not agree**", None: "not assessed"}[agrees]
            L.append(f"- {text}: {verdict} — {ev}.")
        L.append("")
    path = store.out / "report.md"
    write_text_atomic(path, "\n".join(L))
    return path
