"""Simulated strangers: shared clips, the body scaled, turned and moved, tracked from the clouds alone."""

import numpy as np
import pytest

from artrack.tracking.config import user_config
from artrack.experiments.strangers import simulate_stranger
from artrack.tracking.points import choose_skin, stranger_dynamics, track_points
from artrack.errors import ArgumentError
from artrack.initialisation.start import stature
from artrack.initialisation.person import PersonNotFoundError

from ..conftest import needs_data

FRAMES = 16  # the start and 15 tracked frames
CONFIG = user_config()  # artrack track's settings: the default particles, 3 layers, the body-part recovery
_HELD_OUT = {}


def _regimes_without(data_dir, clip):
    """The two regimes learned from every shared recording but the tracked one: a prior that never saw this
    person (uncalibrated, for speed: the standing regime these strangers get uses no calibration)."""
    if clip not in _HELD_OUT:
        from artrack.io.bvh import read_bvh
        from artrack.priors.library.pooled import prepare_training
        from artrack.priors.library.regimes import fit_regimes

        paths = sorted((data_dir / "bandai").glob("*.bvh")) + sorted((data_dir / "cmu").glob("*.bvh"))
        clips = [prepare_training(read_bvh(p), p.stem) for p in paths if p.stem != clip]
        assert len(clips) == len(paths) - 1
        _HELD_OUT[clip] = fit_regimes(clips, calibrate=False)
    return _HELD_OUT[clip]


def _heading_error_deg(a, b):
    return abs(float(np.rad2deg(np.angle(np.exp(1j * (a - b))))))


CASES = [  # clip, scale, turn (deg), cameras, seed (of the start and the filter)
    ("wave-both-hands_normal_001", 0.8, 40.0, 1, 2),  # seed 2: the start folded an arm onto the face before
                                                      # the overlap term (models/overlap.py)
    ("wave-both-hands_normal_001", 1.2, 180.0, 1, 0),
    ("bye_normal_001", 1.0, 180.0, 4, 0),   # fused clouds of four cameras, no floor, no camera centre
    ("bye_normal_001", 1.0, 180.0, 4, 1),   # the same at another seed: the front/back choice of a full skin
]
_RUNS = {}


def _run(data_dir, case):
    """Simulate and track one stranger (kept for the process's other tests of the same case)."""
    if case not in _RUNS:
        clip, scale, turn, cameras, seed = case
        s = simulate_stranger(data_dir / "bandai" / f"{clip}.bvh", scale=scale, turn_deg=turn,
                              shift=(1.5, 0.0, -1.0), frames=FRAMES, cameras=cameras)
        result, _, init = track_points(s["clouds"], config=CONFIG, seed=seed, camera_centre=s["camera_centre"],
                                       truth=s["truth"], name=clip, library=_regimes_without(data_dir, clip))
        _RUNS[case] = (s, result, init)
    return _RUNS[case]


@needs_data
@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_simulated_stranger_is_found_sized_turned_and_tracked(data_dir, case):
    # one test a case, not two: the start dominates the cost, and parallel workers would each pay for it
    s, result, init = _run(data_dir, case)
    clip, _, _, cameras, _ = case
    assert result.metrics["skin"] == ("half" if cameras == 1 else "full")
    # the two regimes learned without the tracked recording; these strangers stand still
    assert result.metrics["prior_source"].startswith("regimes:") and "10 clips" in result.metrics["prior_source"]
    assert result.metrics["regime"]["regime"] == "standing" and result.metrics["dynamics"] == "random-walk"
    assert result.metrics["config"]["layers"] == 3 and result.metrics["config"]["recovery"] is True
    true_h = stature(s["model"])
    assert abs(init.height - true_h) / true_h <= 0.05, (init.height, true_h)
    assert _heading_error_deg(init.heading, s["heading"]) <= 20.0, (np.rad2deg(init.heading),
                                                                    np.rad2deg(s["heading"]))
    # the start is on the person: the first tracked frame within 10 cm, and the track explains the clouds
    assert result.error_per_frame[0] <= 0.10, result.error_per_frame[0]
    assert result.metrics["fit_share"] > 0.4 and not result.metrics["lost_frames"]
    if cameras > 1:  # fused clouds (the real multi-Kinect case): every limb lies inside the cloud, every frame
        from scipy.spatial import cKDTree

        model, b = init.model, init.model.bones
        for t, P in enumerate(s["clouds"]):
            mid = 0.5 * (result.positions[t, b[:, 0]] + result.positions[t, b[:, 1]])
            d, _ = cKDTree(P @ init.rotation.T).query(mid)
            assert np.all(d <= model.radii + 0.08), (t, np.round(d - model.radii, 3))
    # issue 10's target, here at one seed a case (for wave x0.8 the seed whose start missed an arm before the
    # overlap term) and at seed 1 for the fused one (the front/back choice of a full skin). Over seeds 0-2
    # these three cases and two more (raising both hands, a punch side-on) reach it 15 times in 15 (3.6-5.8
    # cm; the closing note of issue 10 has the table)
    assert result.metrics["error_m"] <= 0.06, result.metrics["error_m"]


@needs_data
def test_clutter_is_ignored_and_an_empty_room_is_an_error(data_dir):
    rng = np.random.default_rng(0)
    s = simulate_stranger(data_dir / "bandai" / "wave-both-hands_normal_001.bvh", shift=(1.0, 0.0, 0.0), frames=3)
    root = s["truth"][0, 0]
    box = root + [-1.1, 0.0, 0.3] + rng.uniform([-0.3, -0.9, -0.25], [0.3, -0.3, 0.25], (300, 3))
    wall = np.stack([rng.uniform(root[0] + 0.8, root[0] + 2.3, 600), rng.uniform(0.1, 2.0, 600),
                     np.full(600, root[2] - 0.8) + rng.normal(0, 0.01, 600)], axis=1)
    clouds = [np.concatenate([c, box, wall]) for c in s["clouds"]]
    opts = dict(n_particles=150, layers=6, refine=False, frames=1)
    from artrack.initialisation.start import initialise

    init = initialise(clouds, rng=rng, skin="half", camera_centre=s["camera_centre"], **opts)
    found = init.diagnostics["clusters_frame0"]
    assert sum(c["person"] for c in found) == 1 and len(found) >= 3
    assert np.linalg.norm((init.root - root)[[0, 2]]) < 0.15  # on the person, not the box or the wall
    with pytest.raises(PersonNotFoundError, match=r"room.npz \(frame 0\)"):
        initialise([np.concatenate([box, wall])] * 2, rng=rng, skin="full", source="room.npz", **opts)


def test_choose_skin():
    assert choose_skin("auto", None) == "full"
    assert choose_skin("auto", np.zeros(3)) == "half"
    assert choose_skin("full", np.zeros(3)) == "full"
    with pytest.raises(ArgumentError, match="camera centre"):
        choose_skin("half", None)
    with pytest.raises(ArgumentError, match="half, full or auto"):
        choose_skin("both", None)


def test_stranger_dynamics():
    assert stranger_dynamics(None, 1 / 30) == "constant-velocity"  # one frame: the library's default
    assert stranger_dynamics(0.003, 1 / 30) == "random-walk"  # 0.09 m/s: standing, swaying
    assert stranger_dynamics(0.03, 1 / 30) == "constant-velocity"  # 0.9 m/s: walking
    assert stranger_dynamics(0.006, 1 / 60) == "constant-velocity"  # 0.36 m/s at 60 Hz


@needs_data
@pytest.mark.slow
def test_a_walking_stranger_gets_the_velocity_model(data_dir):
    from artrack.initialisation.start import initialise

    s = simulate_stranger(data_dir / "bandai" / "walk_normal_001.bvh", shift=(1.0, 0.0, 0.0), frames=4, start=30)
    init = initialise(s["clouds"], rng=np.random.default_rng(0), skin="half", camera_centre=s["camera_centre"],
                      n_particles=150, layers=6, refine=False, frames=4)
    true_speed = np.linalg.norm((s["truth"][-1, 0] - s["truth"][0, 0])[[0, 2]]) / 3 * 30
    assert abs(init.diagnostics["root_step_m"] * 30 - true_speed) < 0.3, (init.diagnostics["root_step_m"], true_speed)
    assert stranger_dynamics(init.diagnostics["root_step_m"], 1 / 30) == "constant-velocity"


def test_tracker_from_points_builds_the_filter_from_the_clouds_alone():
    import artrack
    from artrack.initialisation.person import voxel_downsample

    s = simulate_stranger(None, turn_deg=30.0, shift=(1.0, 0.0, 0.0), frames=3)  # the built-in motion
    cheap = dict(n_particles=120, layers=5, refine=False, search_points=300)
    tracker, init = artrack.tracker_from_points(s["clouds"][:2], config=user_config(particles=60), seed=0,
                                                camera_centre=s["camera_centre"], init_frames=2,
                                                init_options=cheap)
    assert tracker.model is init.model and tracker.n_particles == 60
    # the filter's particles at the start's pose; where the start kept both front/back senses, half at each
    other = init.theta0 if init.theta0_other is None else init.theta0_other
    np.testing.assert_allclose(tracker.particles[:30], np.repeat(init.theta0[None], 30, axis=0))
    np.testing.assert_allclose(tracker.particles[30:], np.repeat(init.model.clip(other[None]), 30, axis=0))
    assert (init.theta0_other is None) == (init.diagnostics["sense"]["sense"] == "decided")
    # the bundled regimes' standing one (per-limb spread), not a recording's prior; the config's settings
    assert type(tracker.prior).__name__ == "LimbScalePrior"
    assert tracker.anneal.layers == 3 and tracker.recovery is not None
    assert tracker.likelihood.skin == "half"  # one camera, its centre known
    # track_points's likelihood: the head measured on the first cloud at the start pose; no depth noise given
    from artrack.core.kinematics import forward_kinematics as fk
    from artrack.observation.likelihood import measure_head_extension

    first = init.canonical_points(voxel_downsample(s["clouds"][0], 1500))
    crown = measure_head_extension(init.model, fk(init.model, init.theta0[None])[0], first)
    assert crown is not None and tracker.likelihood.head_extension == crown
    assert tracker.likelihood.depth_noise == 0.0
    # the filter continues from the start (the start's accuracy is the slow tests' business): the first
    # step's estimate stays within a few cm of the start pose, in the same (canonical) frame as the start
    from artrack.core.kinematics import forward_kinematics

    est = tracker.step(init.canonical_points(voxel_downsample(s["clouds"][1], 1500)))
    start = forward_kinematics(init.model, init.theta0[None])[0]
    assert np.linalg.norm(est.positions - start, axis=1).mean() < 0.05
    with pytest.raises(ArgumentError, match="no frames"):
        artrack.tracker_from_points([], camera_centre=s["camera_centre"])
    with pytest.raises(ArgumentError, match="depth_noise"):
        artrack.tracker_from_points(s["clouds"][:2], camera_centre=s["camera_centre"], depth_noise=-1.0)
    noisy, _ = artrack.tracker_from_points(s["clouds"][:2], config=user_config(particles=20), seed=0,
                                           camera_centre=s["camera_centre"], init_frames=2, init_options=cheap,
                                           depth_noise=0.0016)
    assert noisy.likelihood.depth_noise == 0.0016
    off, _ = artrack.tracker_from_points(s["clouds"][:2], config=user_config(particles=20, rays="off"), seed=0,
                                         camera_centre=s["camera_centre"], init_frames=2, init_options=cheap,
                                         depth_noise=0.0016)
    assert off.likelihood.depth_noise == 0.0
    # the bundled library's trunk prior is in the weights, and in the recovery's search; off: the likelihood alone
    assert noisy.likelihood.trunk.dof_names == ("spine.Rx", "spine.Rz", "spine.Ry",  # + the hips'
                                                "l_hip.Rz", "l_hip.Ry", "r_hip.Rz", "r_hip.Ry")
    assert noisy.recovery.trunk is noisy.likelihood.trunk
    bare, _ = artrack.tracker_from_points(s["clouds"][:2], config=user_config(particles=20, trunk="off"), seed=0,
                                          camera_centre=s["camera_centre"], init_frames=2, init_options=cheap)
    assert not hasattr(bare.likelihood, "trunk") and bare.recovery.trunk is None
