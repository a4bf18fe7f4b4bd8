"""The regimes as clip options: frame rate, depth noise, occlusion."""

from __future__ import annotations

import numpy as np
import pytest

from artrack.simulation.perturbations import occlusion_frames, parse_occlusion
from artrack.tracking.clip import prepare_clip


def test_parse_occlusion():
    assert parse_occlusion("0.3:0.7") == (0.3, 0.7)
    assert parse_occlusion(None) is None and parse_occlusion("none") is None
    assert parse_occlusion((0.1, 0.2)) == (0.1, 0.2)
    for bad in ("0.7:0.3", "1", "a:b", "0:1.5"):
        with pytest.raises(ValueError, match="occlusion"):
            parse_occlusion(bad)
    m = occlusion_frames(11, (0.0, 0.5))
    assert not m[0] and m[1:5].all() and not m[5:].any()


def test_frame_step_depth_noise_and_occlusion():
    base = prepare_clip(None, 9, points=300)
    half = prepare_clip(None, 5, points=300, frame_step=2)
    assert half.n_frames == 5 and half.frame_time == pytest.approx(2 * base.frame_time)
    np.testing.assert_array_equal(half.theta, base.theta[::2])
    noisy = prepare_clip(None, 3, points=300, depth_noise=3.0)
    assert noisy.camera.sigma_disparity == pytest.approx(3 * base.camera.sigma_disparity)
    occ = prepare_clip(None, 9, points=300, occlusion="0.3:0.7")
    hidden = occlusion_frames(9, (0.3, 0.7))
    for t in range(9):
        if hidden[t]:
            # the image-right half is gone: fewer points, none right of the subject's centre line
            assert len(occ.points[t]) < 0.8 * len(base.points[t])
            x = occ.camera.to_camera(occ.points[t])[:, 0]
            centre = occ.camera.to_camera(occ.truth[t].mean(axis=0))[0]
            assert np.all(x <= centre + 0.5)
        else:
            np.testing.assert_array_equal(occ.points[t], base.points[t])
    with pytest.raises(ValueError, match="frame_step"):
        prepare_clip(None, 3, frame_step=0)
