"""A motion library: the priors' variances learned from many recordings, shipped with the package.

The paper learns each prior's diagonal variances from the clip it tracks
(Sec. 5); a user tracking a new person has no such clip. A
:class:`PriorLibrary` holds what the three priors learn — for both dynamics,
the first-order random walk and the second-order constant-velocity model of
:mod:`.dynamics` — pooled over a set of recordings, keyed by NAME, so that it
applies to any tracking skeleton with those names (:data:`artrack.core.humans.MODEL_POINTS`):

* ``variances[dynamics]["dofs"]``: ``{DoF name: variance}`` of the one-frame
  change of the fitted angles (angular prior), rad²;
* ``variances[dynamics]["points"]``: ``{end-effector name: [vx, vy, vz]}`` of the
  one-frame change of the recorded end-effector (spatial priors);
* ``velocity``: ``{root DoF name: {"damping": ρ, "spread": var, "noise": var, "pose_noise": var}}`` of the
  constant-velocity model (:class:`~.dynamics.ConstantVelocityPrior`);
* ``calibration[prior][dynamics]``: ``{"factor": g, "points": {name: c}}`` —
  std factors found by :mod:`.calibration`;
* ``trunk``: the mean and std of the spine joint's angles over every frame (:mod:`.trunk`; rad), or
  absent (a file written before it, or another skeleton: no trunk prior);
* ``provenance``: clips, frames, rates, dataset attribution, artrack version.

Size independence. Lengths are stored in STATURES (the tracking skeleton's
standing height, :func:`stature`): every spatial variance and every variance
of a root translation is divided by the recording's stature², and
:meth:`PriorLibrary.make_prior` multiplies by the tracked model's. A child's
hand then moves proportionally less than an adult's; angles are unitless and
stored as they are.

Pooling. Every clip's frame-to-frame differences are computed within the clip
(never across two clips) and pooled. Clips are first brought to the library's
rate (30 Hz by default): decimated by the nearest integer factor (120 Hz -> every
4th frame), and whatever ratio remains (a 25 Hz clip, or 100 Hz decimated to
33 Hz) is absorbed by scaling each clip's variances by Δt_library / Δt_clip —
the random walk's variance grows linearly with the time step. The
random-walk variances are second moments about ZERO, not variances about
the mean change: the prior is a zero-mean walk, so a clip's steady drift (a
walk) is spread the prior must put, not something to subtract. The two
horizontal axes (x, z; y is up) are pooled into one, since the heading of a
recording says nothing about the heading of the next person.

Dynamics. For the constant-velocity model the root DoFs C get, per DoF (x and
z pooled), the damping ρ = Σ Δ_t Δ_{t-1} / Σ Δ_{t-1}² (least squares, clipped
to [0, 1]), the residual r_t = Δ_t − ρ Δ_{t-1} split into the velocity's noise
("noise") and the pose's ("pose_noise", the base prior's variance on C) by its
variance and lag-1 autocovariance (see :mod:`.dynamics`), and E[Δ²] as the
spread of the initial velocities; the spatial priors' point
variances become the second moments of F(θ_t) − F(θ'_t), the end-effectors'
motion left once the root's predicted motion θ'_t is applied.

Other frame times. :meth:`PriorLibrary.make_prior` with ``frame_time`` scales
to the tracked clip's rate with r = frame_time / library frame time: noise
variances × r, velocity spreads × r², damping ρ^r.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..._version import __version__
from ...core.kinematics import forward_kinematics
from ...core.motion import Motion
from ...core.skeleton import TRANSLATION, Skeleton
from ...errors import ArgumentError, LibraryError
from ..state.dynamics import DYNAMICS, ConstantVelocityPrior, velocity_scope_dofs
from ..learning import ANGLE_FLOOR, POSITION_FLOOR, dof_scales, end_effector_scales, recorded_end_effectors

__all__ = ["PriorLibrary", "TrainingClip", "prepare_training", "fit_library", "save_library", "load_library",
           "default_library", "stature", "FORMAT", "FORMAT_VERSION", "DEFAULT_LIBRARY_PATH", "LIBRARY_RATE",
           "PRIOR_NAMES", "DYNAMICS", "DEFAULT_DYNAMICS"]

FORMAT = "artrack-prior-library"
FORMAT_VERSION = 1
#: frames per second the library's variances describe
LIBRARY_RATE = 30.0
PRIOR_NAMES = ("angular", "projected", "tangent")
#: the dynamics ``artrack track`` uses with a library (the one that tracked the library's clips better)
DEFAULT_DYNAMICS = "constant-velocity"
#: which DoFs carry a velocity in a learned library (see :func:`fit_library`)
VELOCITY_SCOPES = ("root", "all", "legs")
DEFAULT_VELOCITY_SCOPE = "root"
DEFAULT_LIBRARY_PATH = Path(__file__).with_name("data") / "default-library.json"
_UP = 1  # world y is up (see DESIGN.md)


def stature(model: Skeleton) -> float:
    """The tracking skeleton's standing height, metres: the vertical extent of its points at the zero pose."""
    y = forward_kinematics(model, model.zero_pose())[:, _UP]
    h = float(y.max() - y.min())
    if not h > 1e-3:
        raise ArgumentError(f"skeleton {model.name!r} has no height at its zero pose")
    return h


# ---------------------------------------------------------------------------------------------- the library
@dataclass(frozen=True)
class PriorLibrary:
    """Learned variances of every prior, by DoF and end-effector name (see the module docstring for units).

    Attributes
    ----------
    frame_time : seconds between the frames the variances describe
    dof_names, end_effector_names : the names the library was learned on (its "skeleton")
    variances : ``{dynamics: {"dofs": {name: var}, "points": {name: [vx, vy, vz]}}}`` (statures² for lengths)
    velocity : ``{root DoF name: {"damping": ρ, "spread": var, "noise": var, "pose_noise": var}}``
    calibration : ``{prior: {dynamics: {"factor": g, "points": {name: c}, ...}}}`` ({} = uncalibrated)
    provenance : ``{"clips": [...], "frames": n, "attribution": [...], "artrack_version": ..., ...}``
    trunk : :meth:`.trunk.TrunkPrior.to_json` of the recordings' trunk angles, or None
    path : the file it was read from (not part of its value)
    """

    frame_time: float
    dof_names: tuple
    end_effector_names: tuple
    variances: dict
    velocity: dict
    calibration: dict
    provenance: dict
    trunk: dict | None = None
    path: str | None = field(default=None, compare=False)

    @property
    def n_clips(self) -> int:
        return len(self.provenance.get("clips", ()))

    @property
    def source(self) -> str:
        """What ``metrics.json`` records as ``prior_source``."""
        bundled = self.path is not None and Path(self.path).resolve() == DEFAULT_LIBRARY_PATH.resolve()
        label = (f"artrack-{self.provenance.get('artrack_version', '?')}" if bundled or self.path is None
                 else str(self.path))
        return f"library:{label} ({self.n_clips} clips)"

    @property
    def trunk_prior(self):
        """The :class:`~.trunk.TrunkPrior` learned with the library, or None."""
        from ..trunk import TrunkPrior

        return None if self.trunk is None else TrunkPrior.from_json(self.trunk)

    @property
    def velocity_scope(self) -> str:
        """Which DoFs carry a velocity: "root" (position and heading) or "all" (every DoF)."""
        return self.provenance.get("velocity_scope", "root")

    def velocity_dofs(self, model: Skeleton) -> np.ndarray:
        """Indices (model order) of the DoFs of ``model`` that carry a velocity: those in :attr:`velocity`."""
        return np.array([i for i, n in enumerate(model.dof_names) if n in self.velocity], dtype=np.int64)

    def uncalibrated(self) -> PriorLibrary:
        return replace(self, calibration={})

    def check_model(self, model: Skeleton) -> None:
        """Raise :class:`LibraryError` unless ``model`` has the DoFs and end-effectors the library knows."""
        missing = [n for n in model.dof_names if n not in self.variances["random-walk"]["dofs"]]
        missing += [n for n in model.end_effector_names if n not in self.variances["random-walk"]["points"]]
        if missing:
            raise LibraryError(f"{self.path or 'the prior library'}: learned on another skeleton; it has no "
                               f"variances for {missing[:6]}{' ...' if len(missing) > 6 else ''} of "
                               f"{model.name!r}")

    def make_prior(self, name: str, model: Skeleton, *, solver: str | None = None, scale: dict | None = None,
                   dynamics: str = "random-walk", frame_time: float | None = None, calibrated: bool = True):
        """A ready prior ``name`` for the tracking skeleton ``model``.

        Parameters
        ----------
        name : "angular", "projected", "tangent" or "brownian" (the projected prior's variances and
            calibration, walked in :class:`~.brownian.BrownianPrior`'s small steps)
        model : the tracking skeleton (its stature scales the spatial variances)
        solver : the projected prior's solver
        scale : extra std factors (the paper's Sec. 6 motion-specific knowledge, as ``--scale``)
        dynamics : "random-walk" (the paper's first-order prior) or "constant-velocity"
        frame_time : seconds between the tracked frames (default: the library's)
        calibrated : apply the stored calibration (default) or not
        """
        from .. import AngularPrior, BrownianPrior, ProjectedPrior, TangentPrior

        walk = name == "brownian"
        name = "projected" if walk else name
        if name not in PRIOR_NAMES:
            raise ArgumentError(f"prior must be one of {', '.join(PRIOR_NAMES)}, got {name!r}")
        if dynamics not in DYNAMICS:
            raise ArgumentError(f"dynamics must be one of {', '.join(DYNAMICS)}, got {dynamics!r}")
        if not isinstance(model, Skeleton):
            raise TypeError(f"model must be a Skeleton, got {type(model).__name__}")
        self.check_model(model)
        r = 1.0 if frame_time is None else float(frame_time) / self.frame_time
        if not (np.isfinite(r) and r > 0):
            raise ArgumentError(f"frame_time must be a positive number of seconds, got {frame_time!r}")
        h2 = stature(model) ** 2
        table = self.variances[dynamics]
        cal = self.calibration.get(name, {}).get(dynamics) if calibrated else None
        if name == "angular":
            var = np.array([table["dofs"][n] for n in model.dof_names])
            var = np.where(np.asarray(model.dof_kind) == TRANSLATION, var * h2, var) * r
            if cal:
                var = var * (cal["factor"] * dof_scales(model, cal["points"])) ** 2
            prior = AngularPrior(model, np.maximum(var, ANGLE_FLOOR))
        else:
            var = np.concatenate([table["points"][n] for n in model.end_effector_names]) * h2 * r
            if cal:
                var = var * (cal["factor"] * end_effector_scales(model, cal["points"])) ** 2
            var = np.maximum(var, POSITION_FLOOR)
            if name == "projected":
                prior = (BrownianPrior if walk else ProjectedPrior)(model, var, **({"solver": solver} if solver else {}))
            else:
                prior = TangentPrior(model, var)
        if scale:
            prior = prior.with_scales(scale)
        if dynamics == "random-walk":
            return prior
        dofs = self.velocity_dofs(model)
        names = [model.dof_names[i] for i in dofs]
        kind = np.asarray(model.dof_kind)[dofs]
        damping = np.array([self.velocity[n]["damping"] for n in names]) ** r
        spread = np.array([self.velocity[n]["spread"] for n in names]) * r * r
        noise = np.array([self.velocity[n].get("noise", 0.0) for n in names]) * r
        spread = np.where(kind == TRANSLATION, spread * h2, spread)
        noise = np.where(kind == TRANSLATION, noise * h2, noise)
        prior = ConstantVelocityPrior(prior, dofs, damping, np.sqrt(spread), np.sqrt(noise))
        return prior


# ---------------------------------------------------------------------------------------------- learning
@dataclass(frozen=True, eq=False)
class TrainingClip:
    """One recording made ready for learning: fitted once, pooled into as many libraries as wanted.

    ``theta`` (T, D) fitted angles and ``truth`` (T, L, 3) recorded end-effectors in metres, both at the
    library's rate (decimated); ``weight`` = Δt_library / Δt_clip multiplies the clip's variances.
    """

    name: str
    source: str | None
    model: Skeleton
    theta: np.ndarray
    truth: np.ndarray
    stature: float
    frame_time: float
    original_rate: float
    original_frames: int
    weight: float

    @property
    def n_frames(self) -> int:
        return self.theta.shape[0]


def prepare_training(motion: Motion, name: str | None = None, *, rate: float = LIBRARY_RATE,
                     fit_options: dict | None = None) -> TrainingClip:
    """Decimate ``motion`` to about ``rate`` frames/s, build its tracking model and fit its angles."""
    from ...manifold.fitting import fit_angles, model_for

    if not isinstance(motion, Motion):
        raise TypeError(f"motion must be a Motion (artrack.read_bvh), got {type(motion).__name__}")
    step = max(1, int(round(motion.frame_rate / rate)))
    m = motion.slice(0, None, step) if step > 1 else motion
    if m.n_frames < 3:
        raise ArgumentError(f"{motion.source or 'the motion'}: {m.n_frames} frames at {m.frame_rate:.1f} Hz; "
                            f"learning needs at least 3")
    model = model_for(m)
    if m.skeleton is model:
        theta = m.theta.copy()
    else:
        theta = fit_angles(m, model, **(fit_options or {})).theta
    if name is None:
        name = "motion" if m.source is None else os.path.splitext(os.path.basename(m.source))[0]
    return TrainingClip(name=name, source=m.source, model=model, theta=theta,
                        truth=recorded_end_effectors(m, model), stature=stature(model), frame_time=m.frame_time,
                        original_rate=motion.frame_rate, original_frames=motion.n_frames,
                        weight=(1.0 / rate) / m.frame_time)


def _dof_differences(clip: TrainingClip) -> np.ndarray:
    """(T-1, D) one-frame changes of the fitted angles: rotations wrapped to (−π, π], translations in statures."""
    d = np.diff(clip.theta, axis=0)
    rot = np.asarray(clip.model.dof_kind) != TRANSLATION
    d[:, rot] = np.angle(np.exp(1j * d[:, rot]))
    d[:, ~rot] /= clip.stature
    return d


def _combine(sums, counts, pooling: str) -> np.ndarray:
    """Pool per-clip sums of squares (lists of (...) arrays, counts): frame-weighted or the median clip's."""
    if pooling == "median":
        return np.median(np.stack([s / n for s, n in zip(sums, counts)]), axis=0)
    return np.sum(sums, axis=0) / np.sum(counts)


def _horizontal_pool(sums, counts, pooling: str = "frames") -> np.ndarray:
    """Second moments per (L, 3) with x and z pooled: (L, 3)."""
    sums = [np.stack([0.5 * (q[:, 0] + q[:, 2]), q[:, 1], 0.5 * (q[:, 0] + q[:, 2])], axis=1) for q in sums]
    return _combine(sums, counts, pooling)


def _pool_dofs(names, values: dict, pooling: str = "frames") -> dict:
    """Pool {name: list of per-clip arrays} into second moments, root x and z together."""
    out = {}
    for n in names:
        partner = {"Tx": "Tz", "Tz": "Tx"}.get(n.rsplit(".", 1)[-1])
        keys = [n] if partner is None else [n, n.rsplit(".", 1)[0] + "." + partner]
        per_clip = [np.concatenate([values[k][i] for k in keys]) for i in range(len(values[n]))]
        out[n] = float(_combine([np.sum(a * a) for a in per_clip], [len(a) for a in per_clip], pooling))
    return out


def _clip_list(motions, names):
    clips = []
    for i, m in enumerate(motions):
        name = None if names is None else names[i]
        clips.append(m if isinstance(m, TrainingClip) else prepare_training(m, name))
    if not clips:
        raise ArgumentError("fit_library needs at least one recording")
    ref = clips[0].model
    for c in clips[1:]:
        if c.model.dof_names != ref.dof_names or c.model.end_effector_names != ref.end_effector_names:
            raise ArgumentError(f"clip {c.name!r} has another tracking skeleton than {clips[0].name!r}")
    return clips


def fit_library(motions, *, names=None, calibrate: bool = True, attribution=(), rate: float = LIBRARY_RATE,
                seed: int = 0, calibration_frames: int = 240, calibration_samples: int = 8,
                pooling: str = "frames", velocity: str = DEFAULT_VELOCITY_SCOPE, progress=None) -> PriorLibrary:
    """Learn a :class:`PriorLibrary` from several recordings (see the module docstring for how).

    Parameters
    ----------
    motions : list of :class:`~artrack.core.motion.Motion` (or :class:`TrainingClip`, already fitted)
    names : clip names for the provenance (default: the file stems)
    calibrate : fit the per-prior calibration (:mod:`.calibration`) on these same recordings
    attribution : strings recorded in the provenance (dataset, licence, acknowledgement)
    rate : frames per second of the library
    seed, calibration_frames, calibration_samples : the calibration's Monte Carlo (deterministic by seed)
    pooling : "frames" (every frame of every clip counts the same) or "median" (the median over clips of
        each clip's second moment: a typical recording's spread, not the most active ones')
    velocity : which DoFs the constant-velocity model moves: "root" (the root's position and heading,
        :func:`~.dynamics.root_dofs`), "all" (every DoF, each with its own learned damping) or "legs"
        (the root's and the legs' DoFs: a walker's legs swing persistently, while gesturing arms reverse)
    """
    if pooling not in ("frames", "median"):
        raise ArgumentError(f"pooling must be 'frames' or 'median', got {pooling!r}")
    if velocity not in VELOCITY_SCOPES:
        raise ArgumentError(f"velocity must be one of {', '.join(VELOCITY_SCOPES)}, got {velocity!r}")
    scope = velocity
    if names is not None and len(names) != len(motions):
        raise ArgumentError(f"names has {len(names)} entries for {len(motions)} motions")
    clips = _clip_list(motions, names)
    model = clips[0].model
    C = velocity_scope_dofs(model, scope)
    dnames, enames = model.dof_names, model.end_effector_names
    rw_d = {n: [] for n in dnames}
    cv_d = {n: [] for n in dnames}
    vel_num = {n: [] for n in dnames}
    rw_p, cv_p, n_rw, n_cv = [], [], [], []
    for c in clips:
        s = np.sqrt(c.weight)
        d = _dof_differences(c)
        for j, n in enumerate(dnames):
            rw_d[n].append(d[:, j] * s)
        dp = np.diff(c.truth, axis=0) / c.stature * s
        rw_p.append(np.sum(dp * dp, axis=0))
        n_rw.append(len(dp))
        # the constant-velocity statistics (velocity scaled linearly: smooth motion)
        dv = d * c.weight
        for j in C:
            vel_num[dnames[j]].append(np.stack([dv[1:, j], dv[:-1, j]], axis=1))
    velocity = {}
    for j in C:
        n = dnames[j]
        partner = {"Tx": "Tz", "Tz": "Tx"}.get(n.rsplit(".", 1)[-1])
        keys = [n] if partner is None else [n, n.rsplit(".", 1)[0] + "." + partner]
        pairs = [p for k in keys for p in vel_num[k]]
        a = np.concatenate(pairs)
        rho = float(np.clip(np.sum(a[:, 0] * a[:, 1]) / max(np.sum(a[:, 1] ** 2), 1e-300), 0.0, 1.0))
        # residual r_t = Δ_t − ρ Δ_{t-1} = a_t + e_t − ρ e_{t-1}: Var r = σ_a² + (1 + ρ²) σ_e², and
        # Cov(r_t, r_{t-1}) = −ρ σ_e² (within each clip) separates the velocity's noise a from the pose's e
        res = [p[:, 0] - rho * p[:, 1] for p in pairs]
        var_r = float(np.mean(np.concatenate(res) ** 2))
        lag = np.concatenate([r[1:] * r[:-1] for r in res if len(r) > 1])
        e2 = float(np.clip(-lag.mean() / rho, 0.0, var_r / (1 + rho * rho))) if rho > 0 else var_r
        velocity[n] = {"damping": rho, "spread": float(np.mean(a[:, 1] ** 2)),
                       "noise": max(var_r - (1 + rho * rho) * e2, ANGLE_FLOOR), "pose_noise": max(e2, ANGLE_FLOOR)}
    for c in clips:
        d = _dof_differences(c) * c.weight
        rho = np.array([velocity[dnames[j]]["damping"] for j in C])
        for j, n in enumerate(dnames):
            if j not in C:
                cv_d[n].append(d[1:, j] * np.sqrt(c.weight) / c.weight)
        # end-effectors' motion left once the root's predicted motion is applied (model positions)
        prev = c.theta[1:-1].copy()
        step = np.diff(c.theta, axis=0)[:-1, C]
        pred = prev.copy()
        pred[:, C] += rho * step
        pred = c.model.clip(pred)
        ee = list(c.model.end_effectors)
        r = (forward_kinematics(c.model, c.theta[2:])[:, ee] - forward_kinematics(c.model, pred)[:, ee])
        r = r / c.stature * np.sqrt(c.weight)
        cv_p.append(np.sum(r * r, axis=0))
        n_cv.append(len(r))
    cv_dofs = _pool_dofs([n for j, n in enumerate(dnames) if j not in C], cv_d, pooling)
    cv_dofs.update({dnames[j]: velocity[dnames[j]]["pose_noise"] for j in C})
    variances = {
        "random-walk": {"dofs": _pool_dofs(dnames, rw_d, pooling),
                        "points": {n: v.tolist() for n, v in zip(enames, _horizontal_pool(rw_p, n_rw, pooling))}},
        "constant-velocity": {"dofs": {n: cv_dofs[n] for n in dnames},
                              "points": {n: v.tolist() for n, v in zip(enames, _horizontal_pool(cv_p, n_cv, pooling))}},
    }
    for table in variances.values():
        table["dofs"] = {k: max(v, ANGLE_FLOOR) for k, v in table["dofs"].items()}
        table["points"] = {k: [max(x, POSITION_FLOOR) for x in v] for k, v in table["points"].items()}
    provenance = {
        "artrack_version": __version__, "format_version": FORMAT_VERSION,
        "clips": [{"name": c.name, "source": None if c.source is None else os.path.basename(c.source),
                   "frames": c.original_frames, "frames_used": c.n_frames, "frame_rate": c.original_rate}
                  for c in clips],
        "frames": int(sum(c.n_frames for c in clips)), "pooling": pooling, "velocity_scope": scope,
        "attribution": [str(a) for a in attribution],
        "units": "angles in rad per frame (variances rad^2); lengths in statures (the tracking skeleton's "
                 "standing height), variances in statures^2",
    }
    from ..trunk import fit_trunk

    trunk = fit_trunk(model, [c.theta for c in clips])
    lib = PriorLibrary(frame_time=1.0 / rate, dof_names=tuple(dnames), end_effector_names=tuple(enames),
                       variances=variances, velocity=velocity, calibration={}, provenance=provenance,
                       trunk=None if trunk is None else trunk.to_json())
    if calibrate:
        from .calibration import calibrate_library

        lib = calibrate_library(lib, clips, PRIOR_NAMES, seed=seed, frames=calibration_frames, samples=calibration_samples,
                                progress=progress)
    return lib


# ---------------------------------------------------------------------------------------------- files
def _to_json(lib: PriorLibrary) -> dict:
    out = {"format": FORMAT, "format_version": FORMAT_VERSION, "frame_time": lib.frame_time,
           "dof_names": list(lib.dof_names), "end_effector_names": list(lib.end_effector_names),
           "variances": lib.variances, "velocity": lib.velocity, "calibration": lib.calibration,
           "provenance": lib.provenance}
    if lib.trunk is not None:
        out["trunk"] = lib.trunk
    return out


def save_library(lib: PriorLibrary, path) -> None:
    """Write ``lib`` as JSON (atomically)."""
    from ...io._json import write_json

    if not isinstance(lib, PriorLibrary):
        raise TypeError(f"lib must be a PriorLibrary, got {type(lib).__name__}")
    write_json(path, _to_json(lib))


def _validate(d, where: str) -> PriorLibrary:
    """The :class:`PriorLibrary` of a parsed file ``where``, every value checked first (:mod:`.validation`)."""
    from ...io._reading import shorten
    from .validation import LibraryChecker

    check = LibraryChecker(where)

    def bad(msg):
        raise LibraryError(f"{where}: {msg}")

    if not isinstance(d, dict) or d.get("format") != FORMAT:
        bad(f"not an artrack prior library (no \"format\": \"{FORMAT}\")")
    version = d.get("format_version")
    if not isinstance(version, int) or isinstance(version, bool) or version != FORMAT_VERSION:
        bad(f"format version {shorten(version)}; this artrack ({__version__}) reads version "
            f"{FORMAT_VERSION} — rebuild it with `artrack learn`")
    for key in ("frame_time", "dof_names", "end_effector_names", "variances", "velocity", "calibration",
                "provenance"):
        if key not in d:
            bad(f"missing key {key!r}")
    from .validation import MAX_FRAME_TIME

    frame_time = check.number(d["frame_time"], "frame_time", 0.0, MAX_FRAME_TIME, open_lo=True,
                              what="a positive number of seconds")
    dn = check.names(d["dof_names"], "dof_names")
    en = check.names(d["end_effector_names"], "end_effector_names")
    from ...core.humans import default_human

    ref = default_human()
    if tuple(dn) != ref.dof_names or tuple(en) != ref.end_effector_names:
        other = sorted(set(ref.dof_names + ref.end_effector_names) - set(dn + en))
        bad(f"made for another skeleton: its names differ from the tracking model's (missing {other[:6]}, "
            f"has {len(dn)} DoFs and {len(en)} end-effectors, the model {ref.n_dof} and {ref.n_end_effectors})")
    check.variances(d["variances"], dn, en, DYNAMICS)
    check.velocity(d["velocity"], dn)
    check.calibration(d["calibration"], PRIOR_NAMES, DYNAMICS, dn + en + list(ref.joint_names))
    check.provenance(d["provenance"])
    scope = d["provenance"].get("velocity_scope", DEFAULT_VELOCITY_SCOPE)
    if scope not in VELOCITY_SCOPES:
        bad(f"provenance.velocity_scope must be one of {', '.join(VELOCITY_SCOPES)}, got {shorten(scope)}")
    trunk = d.get("trunk")  # optional: a file written before the trunk prior has none
    if trunk is not None:
        from ..trunk import TrunkPrior

        check.trunk(trunk, dn)
        try:
            TrunkPrior.from_json(trunk)
        except ArgumentError as e:
            bad(str(e))
    return PriorLibrary(frame_time=frame_time, dof_names=tuple(dn), end_effector_names=tuple(en),
                        variances=d["variances"], velocity=d["velocity"], calibration=d["calibration"],
                        provenance=d["provenance"], trunk=trunk, path=where)


def read_library_json(path):
    """The parsed JSON of a prior-library file; :class:`LibraryError` naming the file when it cannot be read."""
    from ...io._reading import parse_json, read_input_text

    where = str(path)
    try:  # a regular file only, never blocking, at most LIBRARY_MAX_BYTES, nested at most MAX_NESTING deep
        text = read_input_text(path, "library", error=LibraryError)
    except OSError as e:
        raise LibraryError(f"{where}: cannot read the prior library ({e.strerror or e})") from None
    # an integer too long to convert stays a HugeInt marker, refused by the validation naming its key
    return parse_json(text, where, LibraryError, keep_huge=True)


def load_library(path) -> PriorLibrary:
    """Read a library written by :func:`save_library`; :class:`LibraryError` naming the file otherwise."""
    return _validate(read_library_json(path), str(path))


def default_library() -> PriorLibrary:
    """The library bundled with artrack (learned from the shared Bandai Namco and CMU clips; see its provenance)."""
    if not DEFAULT_LIBRARY_PATH.is_file():
        raise LibraryError(f"{DEFAULT_LIBRARY_PATH}: the bundled prior library is missing from this installation")
    return load_library(DEFAULT_LIBRARY_PATH)
