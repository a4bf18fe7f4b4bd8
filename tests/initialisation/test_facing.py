"""Front or back (models/facing.py): the choice between two senses of a heading, and the start's use of it."""

import numpy as np
import pytest

from artrack.errors import ArgumentError
from artrack.initialisation.facing import TIE_PER_POINT, choose_sense, hands_forward, sense_kept
from artrack.initialisation.start import initialise, scaled_human
from artrack.simulation.sensor import StereoCamera, simulate_points


def _pose(model, heading, forearms=-1.4):
    th = model.zero_pose()
    th[model.dof_index("pelvis.Ty")] = 0.95
    th[model.dof_index("pelvis.Ry")] = heading
    for side in "lr":
        th[model.dof_index(f"{side}_elbow.Rx")] = forearms  # elbows bent: the forearms point forward
    return th


@pytest.mark.parametrize("heading", [0.0, 0.7, np.pi, 4.0])
def test_hands_forward_measures_along_the_facing(heading):
    m = scaled_human(1.75)
    assert hands_forward(m, _pose(m, heading, 0.0)) == pytest.approx(0.0, abs=1e-12)  # arms hanging
    # elbows bent 90°: the wrists a forearm's length in front of the shoulders, whatever the heading
    forearm = float(np.linalg.norm(m.offsets[m.index("l_wrist")]))
    assert hands_forward(m, _pose(m, heading, -np.pi / 2)) == pytest.approx(forearm, abs=1e-9)
    th = _pose(m, heading, 0.0)
    for side in "lr":  # straight arms swung back by 0.6 rad: the hands behind the shoulders' plane
        th[m.dof_index(f"{side}_shoulder.Rx")] = 0.6
    arm = forearm + float(np.linalg.norm(m.offsets[m.index("l_elbow")]))
    assert hands_forward(m, th) == pytest.approx(-arm * np.sin(0.6), abs=1e-9)


def test_choose_sense_by_score_unless_a_tie():
    pts = 1000
    tie = TIE_PER_POINT * pts
    assert choose_sense([-100.0, -100.0 - 2 * tie], [-0.1, 0.1], pts) == (0, "score")  # clearly better
    assert choose_sense([-100.0 - 2 * tie, -100.0], [0.1, -0.1], pts) == (1, "score")
    assert choose_sense([-100.0, -100.0 - 0.5 * tie], [-0.05, 0.08], pts) == (1, "hands")  # a tie: the hands
    assert choose_sense([-100.0, -100.0 - 0.5 * tie], [0.08, -0.05], pts) == (0, "score")
    assert choose_sense([-5.0], [0.0], pts) == (0, "score")
    with pytest.raises(ArgumentError):
        choose_sense([-1.0, -2.0], [0.0], pts)


@pytest.mark.slow
@pytest.mark.parametrize("heading", [0.4 + np.pi])  # either sense: both are always fitted
def test_the_start_tells_front_from_back_in_a_fused_cloud(heading):
    # four cameras all round, no camera centre: the full skin, the front and the back alike but for the
    # elbows, which bend forward only
    m = scaled_human(1.75)
    th = _pose(m, heading)
    rng = np.random.default_rng(3)
    cams = [StereoCamera.from_look_at((3 * np.sin(a), 1.4, 3 * np.cos(a)), (0.0, 1.0, 0.0))
            for a in np.arange(4) * np.pi / 2 + 0.3]
    clouds = [np.concatenate([simulate_points(m, th, c, rng, 400) for c in cams]) for _ in range(2)]
    init = initialise(clouds, rng=np.random.default_rng(0), skin="full", up="y", frames=2, n_particles=150,
                      layers=6, search_points=400, fit_iterations=6, restarts=1)
    err = abs(np.rad2deg(np.angle(np.exp(1j * (init.heading - heading)))))
    assert err <= 20.0, (np.rad2deg(init.heading), np.rad2deg(heading), init.diagnostics["size_scores"])
    sense = init.diagnostics["size_scores"]["sense"]
    assert sense["by"] in ("score", "hands")
    kept = [h for h in init.diagnostics["size_scores"]["hypotheses"] if h["hypothesis"] == sense["kept"]][0]
    assert kept["hands_forward_m"] > 0.1  # the kept fit has the forearms in front


def test_a_fused_cloud_ties_on_a_wider_gap():
    from artrack.initialisation.facing import FULL_SKIN_TIE, TIE_PER_POINT, tie_for

    assert tie_for("half") == TIE_PER_POINT and tie_for("full") == FULL_SKIN_TIE * TIE_PER_POINT
    # 800 points: the score's winner leads by 0.024 a point, the other sense holds its hands in front
    scores, forward = [-232.7, -252.5], [-0.05, 0.10]
    assert choose_sense(scores, forward, 800, tie_for("half")) == (0, "score")  # one camera: the score decides
    assert choose_sense(scores, forward, 800, tie_for("full")) == (1, "hands")  # fused: a tie, both kept
    assert sense_kept(choose_sense(scores, forward, 800, tie_for("full"))[1]) == "both kept"
    assert choose_sense([-200.0, -260.0], forward, 800, tie_for("full")) == (0, "score")  # clearly better wins
