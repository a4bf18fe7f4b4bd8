"""Benchmark section ``init``: the start from the clouds alone, on a simulated stranger.

The benchmark clip (or the built-in motion without the data folder) is made a
stranger (:func:`artrack.experiments.strangers.simulate_stranger`): its
recorded body scaled by 1.1, turned 120° about the vertical and moved 1.5 m
across the room, filmed by one stereo camera (1000 points a frame). The
initialisation (:func:`artrack.initialisation.start.initialise`, default
settings, first 5 frames) is timed once after a warm-up on the same clouds
(the compiled kernels are not counted), and its errors are reported: the
height against the true model's, the heading against the recorded root's, and
the mean end-effector distance at frame 0.
"""

from __future__ import annotations

import time

import numpy as np

from .data import bench_clip_or_builtin

SCALE, TURN_DEG, SHIFT = 1.1, 120.0, (1.5, 0.0, -1.0)


def run() -> dict:
    from ..core.kinematics import forward_kinematics
    from ..experiments.strangers import simulate_stranger
    from ..initialisation.start import initialise, stature

    path, name = bench_clip_or_builtin()
    s = simulate_stranger(path, scale=SCALE, turn_deg=TURN_DEG, shift=SHIFT, frames=6)
    initialise(s["clouds"][:1], rng=np.random.default_rng(1), skin="half", camera_centre=s["camera_centre"],
               frames=1, n_particles=50, layers=2, refine=False)  # warm-up: compilation
    t0 = time.perf_counter()
    init = initialise(s["clouds"], rng=np.random.default_rng(0), skin="half", camera_centre=s["camera_centre"])
    seconds = time.perf_counter() - t0
    pos = forward_kinematics(init.model, init.theta0[None])[0, init.model.end_effectors]
    truth = s["truth"][0] @ init.rotation.T
    true_h = stature(s["model"])
    dh = float(np.rad2deg(np.angle(np.exp(1j * (init.heading - s["heading"])))))
    return {"clip": name, "scale": SCALE, "turn_deg": TURN_DEG, "seconds": round(seconds, 2),
            "height_m": round(init.height, 3), "true_height_m": round(true_h, 3),
            "height_error_pct": round(100 * (init.height - true_h) / true_h, 2), "heading_error_deg": round(dh, 1),
            "frame0_error_cm": round(100 * float(np.linalg.norm(pos - truth, axis=1).mean()), 2),
            "up_axis": init.up_axis, "up_source": init.up_source}
