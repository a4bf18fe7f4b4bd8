"""TrackConfig.rays: the depth noise along the rays with a library prior, the paper's distance otherwise."""

import dataclasses

import numpy as np
import pytest

from artrack.errors import ArgumentError
from artrack.tracking.config import TrackConfig
from artrack.tracking.likelihood_settings import check_depth_noise, ray_noise, sequence_depth_noise
from artrack.tracking.clip import prepare_clip, recorded_clip
from artrack.tracking.run import run_tracking
from artrack.simulation.sensor import StereoCamera


@pytest.fixture(scope="module")
def clip():
    return prepare_clip(None, 3, points=400)


def test_the_cameras_depth_noise_is_sigma_z_over_depth_squared():
    cam = StereoCamera()
    for z in (1.0, 3.0, 8.0):
        assert cam.depth_noise * z * z == pytest.approx(float(cam.depth_sigma(z)), rel=1e-12)
    assert cam.depth_noise == pytest.approx(cam.sigma_disparity / (cam.fx * cam.baseline), rel=1e-15)


def test_which_noise_the_likelihood_weighs_the_rays_by(clip):
    kappa = clip.camera.depth_noise
    assert kappa > 0 and TrackConfig.paper().rays == "auto"
    assert ray_noise(clip, TrackConfig.paper(), None) == 0.0             # learned from the clip: the paper's
    assert ray_noise(clip, TrackConfig.paper(), "lib") == kappa          # a library prior: the camera's
    assert ray_noise(clip, TrackConfig.paper(rays="camera"), None) == kappa
    assert ray_noise(clip, TrackConfig.paper(rays="off"), "lib") == 0.0
    known = dataclasses.replace(clip, camera=None, depth_noise=0.0021)   # a recorded cloud's sensor
    assert ray_noise(known, TrackConfig.paper(), "lib") == 0.0021
    unknown = dataclasses.replace(clip, camera=None)
    assert ray_noise(unknown, TrackConfig.paper(), "lib") == 0.0
    fused = dataclasses.replace(clip, skin="full")                  # no single ray per point
    assert ray_noise(fused, TrackConfig.paper(rays="camera"), None) == 0.0


def test_the_noise_used_is_recorded(clip):
    r = run_tracking(clip, TrackConfig.paper(particles=8, rays="camera"), 0, warm_up=False)
    assert r.metrics["depth_noise_per_m"] == clip.camera.depth_noise
    paper = run_tracking(clip, TrackConfig.paper(particles=8), 0, warm_up=False)
    assert paper.metrics["depth_noise_per_m"] == 0.0
    # the rays change the weights, so the track (same seed)
    assert not np.array_equal(r.theta, paper.theta)


def test_bad_rays_and_noise_are_refused():
    with pytest.raises(ArgumentError, match="rays"):
        TrackConfig.paper(rays="sometimes")
    for bad in (-1.0, float("nan"), float("inf"), True, "0.1"):
        with pytest.raises(ArgumentError, match="depth_noise"):
            check_depth_noise(bad)
    assert check_depth_noise(None) is None and check_depth_noise(0) == 0.0


def test_a_recorded_clip_carries_its_sensors_noise():
    from artrack.io.pointclouds import PointCloudSequence

    cam = StereoCamera(sigma_disparity=0.1)
    frames = [np.zeros((5, 3)), np.ones((5, 3))]
    seq = PointCloudSequence(frames, camera=cam.to_dict())
    assert sequence_depth_noise(seq) == pytest.approx(cam.depth_noise, rel=1e-15)
    assert recorded_clip(seq, None)[0].depth_noise == pytest.approx(cam.depth_noise, rel=1e-15)  # the file's
    assert recorded_clip(seq, None, depth_noise=0.0016)[0].depth_noise == 0.0016               # the user's
    bare = PointCloudSequence(frames)
    assert sequence_depth_noise(bare) is None and recorded_clip(bare, None)[0].depth_noise is None
    assert sequence_depth_noise(PointCloudSequence(frames, camera={"fx": 0, "baseline": 0.1,
                                                                   "sigma_disparity": 0.1})) is None
    with pytest.raises(ArgumentError, match="depth_noise"):
        recorded_clip(seq, None, depth_noise=-2.0)
