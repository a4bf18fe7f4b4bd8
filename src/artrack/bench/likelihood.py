"""Benchmark section ``likelihood``: the half-cylinder likelihood of many particles.

N = 1500 particles around a true pose of the tracking skeleton of
``wave-both-hands_normal_001.bvh`` (or the built-in motion when the shared data
are absent), K = 1000 points from the simulated stereo camera. Reports the
pruned Numba kernel (``ms``) against the NumPy reference (``reference_ms``)
in the same run, and checks that they agree. ``rays_ms`` is the tracker's likelihood with the camera's depth
noise along the rays (the default with a library prior), ``rays_reference_ms`` its NumPy reference and
``rays_max_rel_diff`` their agreement. The 1-minute load average when
the section starts and the compiled kernel's thread count are reported with
the timings: on a shared machine they say how far ``ms`` can be trusted.
"""

from __future__ import annotations

import os

import numpy as np

from . import best_of
from .data import bench_model

N_PARTICLES = 1500
N_POINTS = 1000


def setup(n_particles: int = N_PARTICLES, n_points: int = N_POINTS, seed: int = 0, frame: int = 100):
    """(likelihood, positions (N, J, 3), points (K, 3), clip name, the camera's depth noise κ (1/m))."""
    from ..core.humans import ground_truth_positions
    from ..observation.likelihood import HalfCylinderLikelihood
    from ..simulation.sensor import StereoCamera, simulate_points_from_positions

    motion, model, clip = bench_model()
    # the built-in motion is recorded on the model itself; a file's joints map onto the model
    truth = motion.positions() if model is motion.skeleton else ground_truth_positions(motion, model)
    frame = min(frame, len(truth) - 1)
    rng = np.random.default_rng(seed)
    camera = StereoCamera.looking_at(truth[0], model.joint_names)
    points = simulate_points_from_positions(model, truth[frame], camera, rng, n_points)
    # Particles: the true joint positions spread by ~3 cm, roughly what a
    # filter's cloud looks like after a prediction step.
    positions = truth[frame][None] + rng.normal(0.0, 0.03, (n_particles,) + truth[frame].shape)
    like = HalfCylinderLikelihood(model, camera.centre)
    return like, positions, points, clip, camera.depth_noise


def _max_rel_diff(fast, ref, positions, points) -> float:
    """The largest relative difference between two likelihoods' values of the same particles."""
    a = fast.log_likelihood_positions(positions, points)
    b = ref.log_likelihood_positions(positions, points)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))


def run() -> dict:
    import numba

    from ..observation.likelihood import HalfCylinderLikelihood

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")

    like, positions, points, clip, kappa = setup()
    ref = HalfCylinderLikelihood(like.skeleton, like.camera_centre, like.sigma, like.tau, backend="numpy")
    fast_ms = best_of(lambda: like.log_likelihood_positions(positions, points), repeat=15)
    ref_ms = best_of(lambda: ref.log_likelihood_positions(positions, points), repeat=2)
    rel = _max_rel_diff(like, ref, positions, points)
    # the same work with the tracker's tempered settings (a wider τ prunes less)
    from ..tracking.config import TrackConfig
    filt = HalfCylinderLikelihood(like.skeleton, like.camera_centre, TrackConfig.sigma, TrackConfig.tau)
    filter_ms = best_of(lambda: filt.log_likelihood_positions(positions, points), repeat=15)
    rays = HalfCylinderLikelihood(like.skeleton, like.camera_centre, TrackConfig.sigma, TrackConfig.tau,
                                  depth_noise=kappa)
    rays_ref = HalfCylinderLikelihood(like.skeleton, like.camera_centre, TrackConfig.sigma, TrackConfig.tau,
                                      depth_noise=kappa, backend="numpy")
    rays_ms = best_of(lambda: rays.log_likelihood_positions(positions, points), repeat=15)
    rays_ref_ms = best_of(lambda: rays_ref.log_likelihood_positions(positions, points), repeat=2)
    rays_rel = _max_rel_diff(rays, rays_ref, positions, points)
    return {
        "ms": fast_ms,
        "reference_ms": ref_ms,
        "speedup_vs_reference": ref_ms / fast_ms,
        "particles": int(positions.shape[0]),
        "points": int(points.shape[0]),
        "bones": int(like.skeleton.n_bones),
        "max_rel_diff": rel,
        "clip": clip,
        "sigma": like.sigma,
        "tau": like.tau,
        "filter_settings_ms": filter_ms,
        "filter_sigma": TrackConfig.sigma,
        "filter_tau": TrackConfig.tau,
        "rays_ms": rays_ms,
        "rays_reference_ms": rays_ref_ms,
        "rays_max_rel_diff": rays_rel,
        "depth_noise_per_m": kappa,
        "threads": int(numba.get_num_threads()),
        "load_avg_1min": float(load),
    }
