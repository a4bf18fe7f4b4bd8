"""The ground-truth-free fit measure: recorded with every run, and a lost track is flagged."""

import dataclasses

import pytest

from artrack.tracking.config import TrackConfig
from artrack.tracking.clip import prepare_clip
from artrack.tracking.run import run_tracking
from artrack.observation.likelihood import LostTrackWarning


@pytest.fixture(scope="module")
def clip():
    return prepare_clip(None, 4, points=300)


def test_a_good_track_explains_its_points(clip):
    r = run_tracking(clip, TrackConfig.paper(particles=40), seed=0)
    m = r.metrics
    assert m["fit_share"] > 0.5 and m["fit_distance_m"] < 0.05 and m["lost_frames"] == []
    assert len(m["fit_share_per_frame"]) == 3 and r.fit_share.shape == (3,) and not r.lost.any()
    assert m["skin"] == "half"


def test_a_track_far_from_the_points_is_flagged_lost_whatever_the_ess(clip):
    away = dataclasses.replace(clip, points=[p + [3.0, 0.0, 0.0] for p in clip.points])
    with pytest.warns(LostTrackWarning, match="explains almost none of the points"):
        r = run_tracking(away, TrackConfig.paper(particles=40), seed=0)
    assert r.metrics["lost_frames"] == [1, 2, 3] and r.lost.all()
    assert r.metrics["fit_share"] == 0.0 and r.metrics["mean_ess"] > 30  # equal weights: ESS ≈ N, yet lost
