"""A Z-up file and a file without a neck go through the whole pipeline: model, fit, simulated camera."""

from __future__ import annotations

import numpy as np
import pytest

from artrack import read_bvh
from artrack.tracking.clip import prepare_clip

from ..io.bvh_corpus import make_bvh, write


@pytest.mark.parametrize("family, up", [("biped", "Z"), ("noneck", "Y"), ("secondlife", "Y")])
def test_prepare_clip_on_wild_files(tmp_path, family, up):
    m = read_bvh(write(tmp_path, make_bvh(family, up=up, frames=3, unit="inch" if family == "secondlife" else "cm")))
    assert m.up_axis == up
    clip = prepare_clip(m, points=200)
    model = clip.model
    ee = list(model.end_effector_names)
    head, ankle = clip.truth[:, ee.index("head")], clip.truth[:, ee.index("l_ankle")]
    assert np.all(head[:, 1] - ankle[:, 1] > 1.2)  # standing along +Y, whatever the file's up axis
    assert clip.fit_residual_m < 0.03
    assert all(len(p) > 50 for p in clip.points)
    # the camera looks at the body from the side, at its height
    assert 0.3 < clip.camera_centre[1] < 2.5
