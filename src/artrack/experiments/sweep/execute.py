"""Running a sweep: the work of one run on a worker, the Dask client, and the loop that survives dying workers."""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from collections.abc import Callable

import numpy as np

from ...errors import SweepError
from ..stats import METRICS
from .spec import RunKey, SweepSpec, gt_seed, run_seed, tasks
from .store import RunStore
from .results import write_results_csv
from .report import write_outputs

log = logging.getLogger(__name__)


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
        from ...tracking.run import run_tracking as track_fn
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


def _prior_for(clip, key: RunKey, spec: SweepSpec, training):
    """The prior a run uses when it is not the paper's own (learned on the scored clip at factor 1):
    the fair protocol's (trained elsewhere, at its calibrated factor), or a sensitivity run's; None
    for the paper protocol's own run, which ``run_tracking`` learns as it always did."""
    from .. import fair

    if spec.protocol == "fair":
        if training is None:
            raise SweepError(f"{key.label}: the fair protocol's prior library is missing")
        return fair.make_prior(training, key.prior, clip.model, clip.frame_time, factor=key.factor or None,
                               solver=spec.run_solver)
    if key.factor:
        from ...tracking.prior_source import learn_prior

        return fair.scaled_prior(learn_prior(key.prior, clip, solver=spec.run_solver), key.factor)
    return None


def run_one(clip, key: RunKey, spec: SweepSpec, pseudo=None, track_fn: Callable | None = None,
            training: dict | None = None) -> dict:
    """One run of the grid (a Dask task): track ``clip`` and return its row (plus a few extras).

    ``pseudo`` is ``(truth, stats)`` from :func:`pseudo_ground_truth` when the
    ground truth is the pseudo one: the metrics are then measured against it,
    while the prior's variances are still learned from the recording.
    ``track_fn`` replaces :func:`artrack.tracking.run.run_tracking` (tests only).
    ``training`` (fair protocol): the PriorLibrary trained without this clip; the clip's own
    motion then gives only the initial pose (frame 0) and, as ground truth, the score.
    """
    if track_fn is None:
        from ...tracking.run import run_tracking as track_fn
    _warm_up(clip, spec, track_fn)
    seed = run_seed(spec.seed, key)
    target = clip if pseudo is None else replace(clip, truth=np.asarray(pseudo[0]))
    config = spec.track_config(key.prior, key.particles)
    if spec.pipeline == "default":
        if training is None:
            raise SweepError(f"{key.label}: the fair protocol's prior library is missing")
        # the held-out library as the default pipeline uses the bundled one: its regime chosen from the
        # clouds, with its trunk prior, measured head and rays (config "auto"); dynamics the config's
        res = track_fn(target, config, seed, library=training, dynamics=config.dynamics)
    else:
        prior = _prior_for(clip, key, spec, training)
        extra = {} if prior is None else {"prior": prior}
        res = track_fn(target, config, seed, learn_from=None if pseudo is None else clip, **extra)
    m = res.metrics
    row = {"clip": key.clip, "prior": key.prior, "particles": int(key.particles), "trial": int(key.trial),
           "seed": seed}
    if key.factor:
        row["factor"] = float(key.factor)
    if spec.protocol != "paper":
        from .. import fair

        row["protocol"] = spec.protocol
        lib = training
        regime = (m.get("regime") or {}).get("regime")
        if hasattr(training, "regime"):  # a RegimeLibrary: the factor of the regime the run chose
            lib = training.regime(regime) if regime else training.moving
        row["std_factor"] = float(key.factor or fair.calibrated_factor(lib, key.prior))
    if spec.pipeline != "paper":  # the paper pipeline's rows keep their keys
        row["pipeline"] = spec.pipeline
        row["ablate"] = spec.ablate
        row["motion_regime"] = regime  # the regime library's choice (moving, standing), None without one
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
def open_client(scheduler: str | None = None, n_workers: int | None = None, timeout: float = 30.0):
    """A ``distributed.Client``: on ``scheduler`` (``tcp://host:port``), or on an embedded LocalCluster.

    A ``scheduler`` is first probed (:func:`~artrack.experiments.sweep.guard.probe_scheduler`: connect and
    handshake within ``timeout`` seconds), and the client's own connection is bounded by the same time,
    so a silent or foreign endpoint is a :class:`SweepError` in seconds, never a hang or a huge allocation.

    The LocalCluster has ``n_workers`` (default: one a core) single-threaded
    worker processes with ``NUMBA_NUM_THREADS=1``, so the Numba kernels of
    parallel runs do not oversubscribe the cores. Both are closed on exit.
    """
    from distributed import Client, LocalCluster

    if scheduler:
        from .guard import connect_client

        client = connect_client(Client, scheduler, timeout)
        try:
            yield client
        finally:
            client.close()
        return
    n = _cores() if n_workers is None else int(n_workers)
    if n < 1:
        raise SweepError(f"workers must be a positive integer, got {n_workers!r}")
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
    rejected: list = field(default_factory=list)  # (RunKey, why): run files not trusted, so run again
    seconds: float = 0.0

    @property
    def complete(self) -> bool:
        return self.done == self.total


def _prepare(spec: SweepSpec, path: str | None):
    from ...tracking.clip import prepare_clip

    return prepare_clip(path, spec.frames, **spec.clip_options())


def _train_fair(spec: SweepSpec, store, client, clips: dict, paths: dict, by_clip: dict, say,
                shared_training=()) -> dict:
    """``{clip: library}`` of the fair protocol for every clip with pending runs.

    The library is a PriorLibrary, or for the default pipeline a RegimeLibrary
    (:func:`artrack.experiments.fair.library_kind`). Read from ``<clip>/fair-library.json`` (or
    ``fair-regimes.json``) when a former call trained it, or from one of the ``shared_training`` folders
    (sweeps whose training is this one's: same clips, frames, frame step, seed and library kind — a study's
    regimes that change only the sensor share it), else trained on the cluster (one task a scored
    clip) on the ``--train`` clips or the sweep's other clips — never the scored one — or, for a single
    clip without ``--train``, the bundled library (if it has not seen that clip).
    """
    from .. import fair

    kind = fair.library_kind(spec)
    which = {} if kind == "pooled" else {"kind": kind}  # the store's keyword, only where not its default
    siblings = [RunStore(f) for f in shared_training]
    out, todo, copied = {}, [], []
    for name, keys in by_clip.items():
        if not keys:
            continue
        lib = store.load_training(name, **which)
        for sib in siblings:
            if lib is not None:
                break
            lib = sib.load_training(name, **which)
            if lib is not None:
                copied.append(name)
        if lib is not None:
            out[name] = lib
        else:
            todo.append(name)
    for name in copied:
        store.save_training(name, out[name], **which)
    if not todo:
        return out
    if spec.train:
        pool = [_prepare(spec, c) for c in spec.train]
    else:
        for name, path in paths.items():
            if name not in clips:
                say(f"preparing {name} (to train on) …")
                clips[name] = _prepare(spec, path)
        pool = [clips[n] for n in paths]
    futures = {}
    for name in todo:
        train_clips = fair.training_set(name, pool)
        if not train_clips and not spec.train and len(pool) == 1:
            say(f"{name}: the bundled prior library (one clip, no --train)")
            out[name] = fair.bundled_regimes_for(name) if kind == "regimes" else fair.bundled_library_for(name)
            continue
        if not train_clips:
            raise SweepError(f"{name}: no clip to train on other than itself; give --train clips")
        what = "the regime library" if kind == "regimes" else "the priors"
        say(f"{name}: learning and calibrating {what} on {', '.join(c.name for c in train_clips)} …")
        futures[name] = client.submit(fair.train_for, kind, train_clips, seed=spec.seed, pure=False, priority=20)
    for name, f in futures.items():
        out[name] = f.result()
    for name in todo:
        store.save_training(name, out[name], **which)
    return out


def _clip_info(clip, spec: SweepSpec, path) -> dict:
    from ...metrics import smoothness

    return {"name": clip.name, "source": path, "frames": int(clip.n_frames), "tracked_frames": int(clip.n_frames - 1),
            "frame_time": float(clip.frame_time), "fit_residual_m": float(clip.fit_residual_m),
            "end_effectors": list(clip.model.end_effector_names),
            "truth_smoothness_m": smoothness(clip.truth[1:]), "points": spec.points}


def run_sweep(spec: SweepSpec, out, *, scheduler: str | None = None, n_workers: int | None = None,
              limit: int | None = None, progress: Callable | None = None, track_fn: Callable | None = None,
              merge_every: int = 10, on_status: Callable | None = None, adopt: bool = False,
              timeout: float = 30.0, shared_training=()) -> SweepOutcome:
    """Run what is not done yet of ``spec``'s grid into ``out``; write ``results.csv`` and ``report.md``.

    Parameters
    ----------
    scheduler : address of a running Dask scheduler; None starts a LocalCluster
    n_workers : LocalCluster size (default one a core)
    limit : run at most this many of the pending runs (then stop, as if interrupted)
    progress : ``progress(done_now, pending_total, row)`` after each finished run
        (also called once with ``row=None`` before the first)
    track_fn : replaces :func:`artrack.tracking.run.run_tracking` (tests of the
        resume machinery only; must be importable by the workers)
    merge_every : rebuild ``results.csv`` after this many finished runs
    on_status : ``on_status(message)`` for stage messages (preparing a clip …)
    adopt : accept a folder with run files but no ``sweep.json`` (keeping the runs sealed with these settings)
    timeout : seconds to connect to ``scheduler`` and get its handshake
    shared_training : sweep folders whose fair-protocol libraries this sweep may take instead of training
        its own (the caller vouches that their training is this sweep's: :func:`artrack.experiments.study`)

    A ``KeyboardInterrupt`` cancels the runs in flight, keeps every finished
    run file, rewrites the CSV and report from them, and is raised again.
    Runs that raise are reported in ``failures`` (no file: a rerun retries them).
    """
    from .folder import check_sweep_folder, claim_sweep_folder
    from .guard import SweepLock

    check_sweep_folder(out, spec.clip_names, adopt=adopt)  # a user's folder, or a user's file at our paths: refused
    claim_sweep_folder(out, spec.clip_names)  # the manifest first, then the files it lists
    with SweepLock(out):  # one sweep a folder at a time
        return _run_sweep(spec, out, scheduler, n_workers, limit, progress, track_fn, merge_every, on_status,
                          adopt, timeout, shared_training)


def _run_sweep(spec, out, scheduler, n_workers, limit, progress, track_fn, merge_every, on_status, adopt,
               timeout, shared_training=()) -> SweepOutcome:
    t_start = time.perf_counter()
    say = on_status or (lambda msg: None)
    store = RunStore(out)
    fingerprint = spec.fingerprint()  # hashes every clip file: once a sweep
    store.init(spec, fingerprint, adopt=adopt)
    keys = tasks(spec)
    pending = [k for k in keys if not store.done(k)]
    skipped = len(keys) - len(pending)
    rejected = sorted(store.rejected.items())
    if rejected:
        say(f"{len(rejected)} run files failed their check and are run again: "
            + "; ".join(f"{k.filename}: {why}" for k, why in rejected[:5]) + (" …" if len(rejected) > 5 else ""))
    if limit is not None:
        if int(limit) < 0:
            raise SweepError(f"limit must be non-negative, got {limit}")
        pending = pending[:int(limit)]
    by_clip = {c: [k for k in pending if k.clip == c] for c in spec.clip_names}
    paths = dict(zip(spec.clip_names, spec.clips))
    outcome = SweepOutcome(out=store.out, total=len(keys), done=skipped, ran=0, skipped=skipped, rejected=rejected)
    if progress is not None:
        progress(0, len(pending), None)
    if pending:
        _execute(spec, fingerprint, store, by_clip, paths, pending, scheduler, n_workers, progress, track_fn,
                 merge_every, say, outcome, timeout, shared_training)
    rows = write_outputs(spec, store.out)
    # the sensitivity runs are not among the report's rows: count them from their files
    outcome.done = len(rows) + sum(store.done(k) for k in keys if k.factor)
    outcome.seconds = time.perf_counter() - t_start
    return outcome


#: how many times a run whose result was lost with a dead worker is submitted again
MAX_RESUBMITS = 3


def _execute(spec, fingerprint, store, by_clip, paths, pending, scheduler, n_workers, progress, track_fn,
             merge_every, say, outcome, timeout=30.0, shared_training=()):
    from distributed import as_completed
    from distributed.client import CancelledError

    token = hashlib.sha256(json.dumps(fingerprint, sort_keys=True).encode()).hexdigest()[:10]
    with open_client(scheduler, n_workers, timeout) as client:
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
            training = (_train_fair(spec, store, client, clips, paths, by_clip, say, shared_training)
                        if spec.protocol == "fair" else {})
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
                f = client.submit(run_one, clip_f, k, spec, pseudo_f, track_fn, training.get(k.clip), retries=1,
                                  key=f"run-{token}-{k.clip}-{k.prior}-{k.particles}-{k.trial}"
                                      f"{f'-x{k.factor:g}' if k.factor else ''}{suffix}")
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

            for clip_name_ in [c for c in clips if by_clip.get(c)]:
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
