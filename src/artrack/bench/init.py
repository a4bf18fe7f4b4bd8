"""Benchmark section ``init``: the start from the clouds alone, on simulated strangers, in paper-filter steps.

The benchmark clip (or the built-in motion without the data folder) is made a
stranger (:func:`artrack.experiments.strangers.simulate_stranger`): its
recorded body scaled by 1.1, turned 120° about the vertical and moved 1.5 m
across the room, filmed by one stereo camera (1000 points a frame). The
initialisation (:func:`artrack.initialisation.start.initialise`, default
settings, first 5 frames) is timed once after a warm-up on the same clouds
(the compiled kernels are not counted), and its errors are reported: the
height against the true model's, the heading against the recorded root's, and
the mean end-effector distance at frame 0.

The time is reported as a ratio, ``paper_steps``: the start's seconds over one
step of the paper's filter (1500 particles, the projected prior, one layer, on
the clip's simulated camera with 1000 points a frame), measured in the same run
right before each start (the median of :data:`REFERENCE_STEPS` steps: :class:`PaperStep`),
so that the number holds from one machine load to the next.
``stage_seconds`` is the start's time per phase (up axis and person, heading
hypotheses, follow-up, body size, bone fit, final fit).

``strangers`` repeats the start over a table of strangers (:data:`STRANGERS`:
headings all round, seen from behind too, one camera or three fused, two body
sizes, several seeds at the back views) with the same errors, the phases and the
front/back verdict (``sense``: "decided" or "both kept"); ``strangers_summary``
gives the worst errors and the median and largest ratio.
"""

from __future__ import annotations

import time

import numpy as np

from .data import bench_clip_or_builtin

SCALE, TURN_DEG, SHIFT = 1.1, 120.0, (1.5, 0.0, -1.0)
#: steps of the paper's filter timed for the reference (median)
REFERENCE_STEPS = 12
#: (turn_deg, cameras, scale, seed) of the strangers table: every heading with one camera (scale 0.92, the
#: benchmark clip) and three fused cameras (scale 1.08, :data:`FUSED_CLIP`), and the back views (150°, 180°)
#: at two more seeds
STRANGERS = tuple([(t, 1, 0.92, 0) for t in (0, 30, 90, 150, 180, 270)]
                  + [(t, 3, 1.08, 0) for t in (0, 30, 90, 150, 180, 270)]
                  + [(t, c, s, seed) for t in (150, 180) for c, s in ((1, 0.92), (3, 1.08)) for seed in (1, 2)])
#: the shared recording the fused strangers are made from (one arm waving), when the data folder is there
FUSED_CLIP = "bye_normal_001.bvh"


class PaperStep:
    """The reference: steps of the paper's filter (1500 particles, projected prior, 1 layer, 1000 points a
    frame) on the clip at ``path`` (None: the built-in motion), compiled before anything is timed.

    :meth:`seconds` is the median of ``steps`` steps, timed when called: measured right before each start, the
    ratio of the two holds while the machine's load changes during the section.
    """

    def __init__(self, path, steps: int = REFERENCE_STEPS):
        from ..filter import Tracker
        from ..tracking.clip import prepare_clip
        from ..tracking.prior_source import learn_prior
        from ..tracking.run import make_likelihood

        clip = prepare_clip(path, steps + 1, points=1000)
        prior = learn_prior("projected", clip)
        likelihood = make_likelihood(clip)
        self._make = lambda: Tracker(clip.model, prior, likelihood, 1500, np.random.default_rng(0), clip.theta[0])
        self._points = clip.points
        warm = self._make()
        for t in range(1, 3):
            warm.step(clip.points[t])

    def seconds(self) -> float:
        tr = self._make()
        return float(np.median([tr.step(self._points[t]).timings["total"] for t in range(1, len(self._points))]))


def paper_step_seconds(path, steps: int = REFERENCE_STEPS) -> float:
    """Median seconds of one step of the paper's filter (1500 particles, projected prior, 1 layer, 1000
    points a frame) on the clip at ``path`` (None: the built-in motion), compilation excluded."""
    return PaperStep(path, steps).seconds()


def _errors(init, s) -> dict:
    from ..core.kinematics import forward_kinematics
    from ..initialisation.start import stature

    pos = forward_kinematics(init.model, init.theta0[None])[0, init.model.end_effectors]
    truth = s["truth"][0] @ init.rotation.T
    true_h = stature(s["model"])
    dh = float(np.rad2deg(np.angle(np.exp(1j * (init.heading - s["heading"])))))
    return {"height_m": round(init.height, 3), "true_height_m": round(true_h, 3),
            "height_error_pct": round(100 * (init.height - true_h) / true_h, 2), "heading_error_deg": round(dh, 1),
            "frame0_error_cm": round(100 * float(np.linalg.norm(pos - truth, axis=1).mean()), 2)}


def _start(s, seed: int):
    from ..initialisation.start import initialise

    t0 = time.perf_counter()
    init = initialise(s["clouds"], rng=np.random.default_rng(seed), skin="half" if s["camera_centre"] is not None
                      else "full", camera_centre=s["camera_centre"])
    return init, time.perf_counter() - t0


def _phases(init) -> dict:
    """The start's seconds per phase, from its cumulative stage clock."""
    tick = init.diagnostics["stage_seconds"]
    out, last = {}, 0.0
    for k, v in tick.items():
        out[k] = round(v - last, 3)
        last = v
    out["rest"] = round(init.diagnostics["seconds"] - last, 3)
    return out


def run() -> dict:
    from ..experiments.strangers import simulate_stranger
    from ..initialisation.start import initialise

    path, name = bench_clip_or_builtin()
    ref = PaperStep(path)
    s = simulate_stranger(path, scale=SCALE, turn_deg=TURN_DEG, shift=SHIFT, frames=6)
    initialise(s["clouds"][:1], rng=np.random.default_rng(1), skin="half", camera_centre=s["camera_centre"],
               frames=1, n_particles=50, layers=2, refine=False)  # warm-up: compilation
    step = ref.seconds()
    init, seconds = _start(s, 0)
    from .data import shared_data_dir

    fused = path if path is None else shared_data_dir() / "bandai" / FUSED_CLIP
    rows = []
    for turn, cameras, scale, seed in STRANGERS:
        st = simulate_stranger(path if cameras == 1 else fused, scale=scale, turn_deg=turn, shift=SHIFT, frames=6, cameras=cameras)
        step_here = ref.seconds()
        i, sec = _start(st, seed)
        rows.append({"clip": (path if cameras == 1 else fused).name if path is not None else name,
                     "turn_deg": turn, "cameras": cameras, "scale": scale, "seed": seed, "seconds": round(sec, 3),
                     "paper_step_ms": round(1e3 * step_here, 2), "paper_steps": round(sec / step_here, 1),
                     **_errors(i, st), "stage_seconds": _phases(i), "sense": i.diagnostics.get("sense", {})})
    ratios = [r["paper_steps"] for r in rows]
    summary = {"starts": len(rows), "median_paper_steps": float(np.median(ratios)),
               "max_paper_steps": float(np.max(ratios)),
               "max_frame0_error_cm": max(r["frame0_error_cm"] for r in rows),
               "max_abs_height_error_pct": max(abs(r["height_error_pct"]) for r in rows),
               "max_abs_heading_error_deg": max(abs(r["heading_error_deg"]) for r in rows),
               "both_senses_kept": sum(r["sense"].get("sense") == "both kept" for r in rows)}
    return {"clip": name, "scale": SCALE, "turn_deg": TURN_DEG, "seconds": round(seconds, 2),
            "paper_step_ms": round(1e3 * step, 2), "paper_steps": round(seconds / step, 1),
            "stage_seconds": _phases(init), "sense": init.diagnostics.get("sense", {}).get("sense"),
            **_errors(init, s), "up_axis": init.up_axis, "up_source": init.up_source,
            "strangers": rows, "strangers_summary": summary}
