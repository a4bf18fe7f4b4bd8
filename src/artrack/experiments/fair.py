"""The fair protocol's training: each prior learned and calibrated without the clip it is scored on.

The paper's protocol (``--protocol paper``) learns every prior's variances from
the very clip it then tracks, at a scale that decides the verdict. The fair
protocol gives every prior its best working conditions *out of sample*, with the
motion library of :mod:`artrack.priors.library.pooled`:

1. **Training set** of a scored clip c (:func:`training_set`): the ``--train`` clips
   if given, else the other clips of the sweep (leave-one-clip-out); a clip named c
   is never in it. A sweep of one clip without ``--train`` uses the bundled library
   (:func:`~artrack.priors.library.pooled.default_library`) — refused when that
   library was itself learned on a clip of that name.
2. **Training** (:func:`train`): :func:`~artrack.priors.library.pooled.fit_library` on
   the training clips — variances pooled over them (differences within each clip,
   lengths in statures, the frame rate accounted for) and calibrated there: one global
   std factor per prior and per-point corrections (:mod:`artrack.priors.library.calibration`).
3. **The prior of a run** (:func:`make_prior`): the library's prior for the scored
   clip's tracking skeleton and frame time. The Brownian prior takes the projected
   prior's spatial variances and calibration (both are walks of the same spatial
   Gaussian). A sensitivity run replaces the calibrated global factor c* by a factor f
   (every standard deviation × f / c*; the per-point corrections kept).

4. **The default pipeline** (``SweepSpec(pipeline="default")``): ``artrack track`` takes its priors, trunk
   prior and dynamics from the bundled two-regime library (:mod:`artrack.priors.library.regimes`), itself
   learned on the shared clips; its held-out equivalent is :func:`train_regimes` (both regimes fitted and
   calibrated on the same training clips as step 2, never the scored one). With the ablation "regimes"
   the pooled library of step 2 stands in for it (:func:`library_kind`).

The entry point is :func:`train` (clips -> library): the scored clip's motion never
reaches it, and the sweep hands a run only the library and the clip's points, first
pose and ground truth (for the score).
"""

from __future__ import annotations

import numpy as np

from ..errors import ArgumentError

__all__ = ["training_clip", "training_set", "train", "make_prior", "calibrated_factor", "scaled_prior",
           "bundled_library_for", "library_kind", "train_regimes", "bundled_regimes_for", "train_for"]


def training_clip(clip):
    """A prepared sweep clip (fitted angles, recorded end-effectors) as a library's training clip — no refit.

    Its variances count with weight Δt_library / Δt_clip, as :func:`~artrack.priors.library.pooled.prepare_training`
    gives a clip that needs no decimation (the random walk's variance grows with the time step).
    """
    from ..priors.library.pooled import LIBRARY_RATE, TrainingClip, stature

    if clip.truth is None or len(clip.theta) < 4:
        raise ArgumentError(f"{clip.name}: a training clip needs its recorded motion (at least 4 frames: the library pools second differences too)")
    return TrainingClip(name=clip.name, source=clip.source, model=clip.model, theta=np.asarray(clip.theta),
                        truth=np.asarray(clip.truth), stature=stature(clip.model), frame_time=clip.frame_time,
                        original_rate=1.0 / clip.frame_time, original_frames=int(len(clip.theta)),
                        weight=(1.0 / LIBRARY_RATE) / clip.frame_time)


def training_set(scored: str, candidates: list) -> list:
    """The clips a scored clip may learn from: every candidate not named ``scored``."""
    return [c for c in candidates if c.name != scored]


def train(clips: list, *, seed: int = 0):
    """The fair protocol's training on ``clips`` (never the scored clip): a calibrated PriorLibrary."""
    from ..priors.library.pooled import fit_library

    if not clips:
        raise ArgumentError("the fair protocol needs at least one training clip")
    return fit_library([training_clip(c) for c in clips], calibrate=True, seed=int(seed))


def bundled_library_for(scored: str):
    """The bundled library, for a one-clip sweep without ``--train``; refused if it has seen ``scored``."""
    from ..priors.library.pooled import default_library

    lib = default_library()
    seen = {c.get("name") for c in lib.provenance.get("clips", ())}
    if scored in seen:
        raise ArgumentError(f"the bundled prior library was learned on {scored!r} itself; the fair protocol "
                            f"needs other clips: add clips to the sweep or give --train CLIPS")
    return lib


def library_kind(spec) -> str:
    """Which held-out library a sweep's runs need: "regimes" (the default pipeline's two-regime library)
    or "pooled" (the paper pipeline's, and the default pipeline's with the regimes ablated)."""
    return "regimes" if spec.pipeline == "default" and spec.ablate != "regimes" else "pooled"


def train_regimes(clips: list, *, seed: int = 0):
    """The held-out two-regime library on ``clips`` (never the scored clip), calibrated as ``artrack learn
    --regimes`` calibrates: :func:`~artrack.priors.library.regimes.fit_regimes`."""
    from ..priors.library.regimes import fit_regimes

    if not clips:
        raise ArgumentError("the fair protocol needs at least one training clip")
    return fit_regimes([training_clip(c) for c in clips], seed=int(seed))


def bundled_regimes_for(scored: str):
    """The bundled two-regime library, for a one-clip sweep without ``--train``; refused if it has seen
    ``scored`` (its moving regime's provenance lists the recordings)."""
    from ..priors.library.regimes import default_regimes

    lib = default_regimes()
    seen = {c.get("name") for c in lib.moving.provenance.get("clips", ())}
    if scored in seen:
        raise ArgumentError(f"the bundled regime library was learned on {scored!r} itself; the fair protocol "
                            f"needs other clips: add clips to the sweep or give --train CLIPS")
    return lib


def train_for(kind: str, clips: list, *, seed: int = 0):
    """:func:`train` ("pooled") or :func:`train_regimes` ("regimes") on ``clips``."""
    return train_regimes(clips, seed=seed) if kind == "regimes" else train(clips, seed=seed)


def calibrated_factor(library, prior: str) -> float:
    """The library's calibrated global std factor c* of ``prior`` (1 for an uncalibrated library)."""
    name = "projected" if prior == "brownian" else prior
    return float(library.calibration.get(name, {}).get("random-walk", {}).get("factor", 1.0))


def scaled_prior(p, factor: float):
    """A prior with every standard deviation multiplied by ``factor`` (the sensitivity runs)."""
    if factor == 1.0:
        return p
    v = p.variances * float(factor) ** 2
    return p._replace(v) if hasattr(p, "_replace") else type(p)(p.skeleton, v)


def make_prior(library, prior: str, model, frame_time: float, *, factor: float | None = None,
               solver: str | None = None):
    """The prior ``prior`` from ``library`` for ``model`` at ``frame_time`` seconds a frame.

    ``factor``: a global std factor instead of the calibrated one (the sensitivity runs).
    """
    base = library.make_prior(prior, model, solver=solver, frame_time=frame_time)
    if factor is not None:
        base = scaled_prior(base, float(factor) / calibrated_factor(library, prior))
    return base
