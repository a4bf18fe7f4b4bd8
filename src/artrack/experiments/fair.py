"""The fair protocol's training: each prior learned and calibrated without the clip it is scored on.

The paper's protocol (``--protocol paper``) learns every prior's variances from
the very clip it then tracks, at a scale that decides the verdict. The fair
protocol gives every prior its best working conditions *out of sample*:

1. **Training set** of a scored clip c: the ``--train`` clips if given, else the
   other clips of the sweep (leave-one-clip-out); a clip named c is never in it.
2. **Variances** (:func:`pooled_variances`): the variance of the frame-to-frame
   changes pooled over the training clips — fitted angles for the angular prior,
   recorded end-effector coordinates for the spatial ones (the learning functions of
   :mod:`artrack.models.priors.learning`, differences taken within each clip).
3. **Std factor** (:func:`calibrate`): one global factor c* on every standard
   deviation, chosen from :data:`CALIBRATION_FACTORS` by the mean tracking error E over
   the training clips, each tracked at a reference particle count with the pooled
   variances of the *other* training clips (nested leave-one-out, so the factor is
   chosen the way it will be used: on a clip the variances did not see). With one
   training clip its own variances are used.

The entry point is :func:`train` — ``train(prior, training_clips, ...) -> Training`` —
so that another training (a library of priors with its own calibration) can replace
it in one place. Only ``training_clips`` reach it: the scored clip's motion cannot.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ArgumentError
from ..models.priors.learning import ANGLE_FLOOR, POSITION_FLOOR

__all__ = ["CALIBRATION_FACTORS", "Training", "pooled_variances", "make_prior", "scaled_prior", "train",
           "calibrate", "training_set"]

#: the std factors the calibration chooses from (a factor c multiplies every standard deviation)
CALIBRATION_FACTORS = (0.5, 0.75, 1.0, 1.5, 2.0, 3.0)


@dataclass(frozen=True)
class Training:
    """A prior's fair training: its variances (before the factor), the chosen factor, the evidence."""

    prior: str
    variances: np.ndarray          # (D,) rad² or (3L,) m², pooled over ``clips``
    factor: float                  # calibrated global std factor c*
    clips: tuple                   # names of the training clips
    calibration: dict = field(default_factory=dict)  # factor -> mean E (m) over the training clips

    def to_json(self) -> dict:
        return {"prior": self.prior, "variances": [float(v) for v in self.variances], "factor": self.factor,
                "clips": list(self.clips), "calibration": {f"{k:g}": v for k, v in self.calibration.items()}}

    @classmethod
    def from_json(cls, d: dict) -> Training:
        return cls(d["prior"], np.asarray(d["variances"], float), float(d["factor"]), tuple(d["clips"]),
                   {float(k): v for k, v in d.get("calibration", {}).items()})


def training_set(scored: str, candidates: list) -> list:
    """The clips a scored clip may learn from: every candidate not named ``scored``."""
    return [c for c in candidates if c.name != scored]


def pooled_variances(prior: str, clips: list) -> np.ndarray:
    """Variances of the frame-to-frame changes pooled over ``clips`` (differences within each clip)."""
    if not clips:
        raise ArgumentError("the fair protocol needs at least one training clip")
    if prior == "angular":
        diffs = [np.diff(c.theta, axis=0) for c in clips]
        floor = ANGLE_FLOOR
    else:
        diffs = [np.diff(c.truth.reshape(len(c.truth), -1), axis=0) for c in clips]
        floor = POSITION_FLOOR
    shapes = {d.shape[1] for d in diffs}
    if len(shapes) != 1:
        raise ArgumentError("the training clips have different tracking models")
    d = np.concatenate(diffs, axis=0)
    if len(d) < 1 or not np.all(np.isfinite(d)):
        raise ArgumentError("the training clips give no finite frame-to-frame changes")
    return np.maximum(d.var(axis=0), floor)


def make_prior(prior: str, model, variances, factor: float = 1.0, solver: str | None = None):
    """The prior ``prior`` on ``model`` with ``variances`` × ``factor``² (every std × factor)."""
    from ..models.priors import PRIORS

    kwargs = {"solver": solver} if (solver and prior in ("projected", "brownian")) else {}
    return PRIORS[prior](model, np.asarray(variances, float) * float(factor) ** 2, **kwargs)


def scaled_prior(p, factor: float):
    """A prior with every standard deviation multiplied by ``factor`` (the sensitivity runs)."""
    if factor == 1.0:
        return p
    v = p.variances * float(factor) ** 2
    return p._replace(v) if hasattr(p, "_replace") else type(p)(p.skeleton, v)


def calibrate(prior: str, clips: list, *, particles: int, seed: int = 0, factors=CALIBRATION_FACTORS,
              solver: str | None = None, track_fn=None) -> dict:
    """``{factor: mean E (m)}`` over ``clips``, each tracked with the pooled variances of the others."""
    if track_fn is None:
        from .run import run_tracking as track_fn
    from .run import TrackConfig

    errors = {float(f): [] for f in factors}
    for i, c in enumerate(clips):
        others = [o for o in clips if o is not c] or [c]
        var = pooled_variances(prior, others)
        config = TrackConfig(prior=prior, particles=int(particles), solver=solver)
        for f in errors:
            # the same filter seed for every factor: the comparison sees the factor, not the noise
            res = track_fn(c, config, np.random.SeedSequence(int(seed), spawn_key=(2, i)),
                           prior=make_prior(prior, c.model, var, f, solver))
            errors[f].append(float(res.metrics["error_m"]))
    return {f: float(np.mean(v)) for f, v in errors.items()}


def train(prior: str, clips: list, *, particles: int = 100, seed: int = 0, factors=CALIBRATION_FACTORS,
          solver: str | None = None, track_fn=None) -> Training:
    """The fair protocol's training of ``prior`` on ``clips`` (never the scored clip): see the module."""
    if not clips:
        raise ArgumentError("the fair protocol needs at least one training clip")
    calib = calibrate(prior, clips, particles=particles, seed=seed, factors=factors, solver=solver,
                      track_fn=track_fn)
    best = min(calib, key=lambda f: (calib[f], abs(np.log(f))))
    return Training(prior, pooled_variances(prior, clips), float(best), tuple(c.name for c in clips), calib)
