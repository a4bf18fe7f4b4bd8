"""The single-precision likelihood kernel (precision="single") against the double one and the settings around it."""

import numpy as np
import pytest

from artrack.core.humans import default_human
from artrack.core.kinematics import forward_kinematics
from artrack.errors import ArgumentError
from artrack.observation.likelihood import HalfCylinderLikelihood, log_likelihood_segments
from artrack.simulation.sensor import StereoCamera, simulate_points


def _scene(seed, n=300, k=1000):
    m = default_human()
    rng = np.random.default_rng(seed)
    truth = m.zero_pose()
    truth[m.dof_index("pelvis.Ty")] = 0.95
    cam = StereoCamera.from_look_at((0.5, 1.3, 3.0), (0.0, 1.0, 0.0))
    P = simulate_points(m, truth, cam, rng, k)
    theta = m.clip(truth[None] + rng.normal(0.0, 0.08, (n, m.n_dof)))
    return m, cam, P, theta


@pytest.mark.parametrize("skin", ["half", "full"])
@pytest.mark.parametrize("seed", range(4))
def test_single_precision_is_within_the_rounding_of_float32_distances(seed, skin):
    m, cam, P, theta = _scene(seed)
    sigma, tau = 0.10, 0.25
    double = HalfCylinderLikelihood(m, cam.centre, sigma, tau, skin=skin)
    single = HalfCylinderLikelihood(m, cam.centre, sigma, tau, skin=skin, precision="single")
    d, s = double.log_likelihood(theta, P), single.log_likelihood(theta, P)
    assert s.dtype == np.float64 and s.shape == d.shape
    # each point's capped squared distance is off by at most a few float32 ulps of the scene's metres
    bound = len(P) * 2 * tau * 1e-6 / (2 * sigma ** 2)
    assert np.max(np.abs(s - d)) <= bound
    assert np.max(np.abs(s - d)) > 0  # it is the float32 kernel
    assert np.array_equal(np.argsort(d)[-20:][::-1][:3], np.argsort(s)[-20:][::-1][:3])  # the best poses agree


def test_far_dummies_and_skinless_bones_stay_far_in_single_precision():
    m, cam, P, theta = _scene(7, n=5, k=200)
    pos = forward_kinematics(m, theta)
    b = m.bones
    a, e = pos[:, b[:, 0]].copy(), pos[:, b[:, 1]].copy()
    e[:, 0] = a[:, 0]  # a bone of zero length has no skin
    args = (a, e, m.radii, P, cam.centre, 0.05, 0.10)
    np.testing.assert_allclose(log_likelihood_segments(*args, precision="single"), log_likelihood_segments(*args),
                               rtol=0, atol=1e-3)
    far = P + 1e6  # every point far beyond τ: each costs τ² (in float32: 1e-8 relative off)
    np.testing.assert_allclose(log_likelihood_segments(a, e, m.radii, far, cam.centre, 0.05, 0.10,
                                                       precision="single"),
                               np.full(5, -len(P) * 0.10 ** 2 / (2 * 0.05 ** 2)), rtol=1e-7, atol=0)


@pytest.mark.parametrize("seed", range(3))
def test_the_depth_noise_kernel_in_single_precision_is_within_rounding(seed):
    m, cam, P, theta = _scene(seed, n=200, k=1000)
    sigma, tau, kw = 0.10, 0.25, dict(depth_noise=0.002)
    d = HalfCylinderLikelihood(m, cam.centre, sigma, tau, **kw).log_likelihood(theta, P)
    s = HalfCylinderLikelihood(m, cam.centre, sigma, tau, precision="single", **kw).log_likelihood(theta, P)
    assert 0 < np.max(np.abs(s - d)) <= len(P) * 2 * tau * 1e-6 / (2 * sigma ** 2)
    far = HalfCylinderLikelihood(m, cam.centre, sigma, tau, precision="single", **kw).log_likelihood(theta, P + 1e6)
    assert np.all(np.isfinite(far)) and np.all(far < 0)


def test_precision_is_checked():
    m = default_human()
    with pytest.raises(ArgumentError, match="precision must be one of double, single"):
        HalfCylinderLikelihood(m, np.zeros(3), precision="half")
    with pytest.raises(ArgumentError, match="numpy reference is double"):
        HalfCylinderLikelihood(m, np.zeros(3), backend="numpy", precision="single")


def test_the_track_config_resolves_auto_as_the_paper_protocol_needs():
    from artrack.tracking.config import TrackConfig
    from artrack.tracking.likelihood_settings import kernel_precision

    assert kernel_precision(TrackConfig(), library=object()) == "single"
    assert kernel_precision(TrackConfig.paper(), library=None) == "double"
    assert kernel_precision(TrackConfig(precision="double"), library=object()) == "double"
    assert kernel_precision(TrackConfig.paper(precision="single"), library=None) == "single"
    with pytest.raises(ArgumentError, match="precision must be one of auto, single, double"):
        TrackConfig(precision="float16")
