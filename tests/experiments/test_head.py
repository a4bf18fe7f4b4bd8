"""TrackConfig.head: the paper's skin when learning from the clip, the measured crown when asked."""

import numpy as np
import pytest

from artrack.core.kinematics import forward_kinematics
from artrack.errors import ArgumentError
from artrack.tracking.config import TrackConfig
from artrack.tracking.likelihood_settings import head_extension
from artrack.tracking.clip import prepare_clip
from artrack.tracking.run import run_tracking
from artrack.observation.likelihood import measure_head_extension


@pytest.fixture(scope="module")
def clip():
    return prepare_clip(None, 3, points=400)


def _measured(clip):
    pose = np.asarray(forward_kinematics(clip.model, clip.model.clip(clip.theta[0]))).reshape(-1, clip.model.n_joints, 3)
    ext = measure_head_extension(clip.model, pose[0], clip.points[0])
    return 0.0 if ext is None else ext


def test_the_paper_protocol_keeps_the_joints_skin(clip):
    assert TrackConfig.paper().head == "auto"
    assert head_extension(clip, TrackConfig.paper(), None) == 0.0          # learned from the clip: the paper's
    assert head_extension(clip, TrackConfig.paper(head="joint"), "lib") == 0.0
    assert head_extension(clip, TrackConfig.paper(), "lib") == _measured(clip)   # with a library: measured


def test_a_measured_head_is_recorded(clip):
    assert _measured(clip) > 0  # the simulated skull reaches above the built-in head point
    r = run_tracking(clip, TrackConfig.paper(particles=8, head="measured"), 0, warm_up=False)
    assert r.metrics["head_extension_m"] == _measured(clip)
    r0 = run_tracking(clip, TrackConfig.paper(particles=8), 0, warm_up=False)
    assert r0.metrics["head_extension_m"] == 0.0


def test_an_unknown_head_is_refused():
    with pytest.raises(ArgumentError, match="head"):
        TrackConfig.paper(head="crown")
