"""The quick start's geometric steps (initialisation/quick.py) and the front/back kept both ways (facing.py)."""

import numpy as np
import pytest

from artrack.errors import ArgumentError
from artrack.filter.tracker import Tracker
from artrack.initialisation.facing import keep_both_senses, sense_kept
from artrack.initialisation.quick import ARMS, grid_poses, heading_scores, parabola_peak
from artrack.initialisation.start import initialise, scaled_human
from artrack.observation.likelihood import HalfCylinderLikelihood
from artrack.search.annealing import SearchScore
from artrack.simulation.sensor import StereoCamera, simulate_points


def test_grid_poses_stand_at_every_heading_with_every_pair_of_arms():
    m = scaled_human(1.75)
    headings = np.arange(12) * np.pi / 6
    X = grid_poses(m, (0.4, -1.2), 0.93, headings)
    C = len(ARMS) ** 2
    assert X.shape == (12 * C, m.n_dof)
    assert np.all(X[:, m.dof_index("pelvis.Tx")] == 0.4) and np.all(X[:, m.dof_index("pelvis.Tz")] == -1.2)
    assert np.all(X[:, m.dof_index("pelvis.Ty")] == 0.93)
    np.testing.assert_array_equal(X[:, m.dof_index("pelvis.Ry")], np.repeat(headings, C))
    assert np.all(m.within_limits(X, atol=1e-12))
    # pose c of a heading: left arm ARMS[c // 3], right arm ARMS[c % 3], the right mirrored in Rz and Ry
    for c in range(C):
        left, right = ARMS[c // len(ARMS)], ARMS[c % len(ARMS)]
        for name in ("shoulder.Rz", "shoulder.Rx", "shoulder.Ry", "elbow.Rx"):
            sign = -1.0 if name.split(".")[1] in ("Rz", "Ry") else 1.0
            assert X[c, m.dof_index(f"l_{name}")] == pytest.approx(np.clip(left[name], m.lower[m.dof_index(
                f"l_{name}")], m.upper[m.dof_index(f"l_{name}")]))
            assert X[c, m.dof_index(f"r_{name}")] == pytest.approx(np.clip(sign * right[name], m.lower[m.dof_index(
                f"r_{name}")], m.upper[m.dof_index(f"r_{name}")]))
    # the trunk, neck and legs at rest
    rest = [i for i, n in enumerate(m.dof_names) if n.split(".")[0] in ("spine", "neck", "l_hip", "r_hip",
                                                                          "l_knee", "r_knee")]
    assert np.all(X[:, rest] == 0.0)


@pytest.mark.parametrize("k", [0, 2, 7])
def test_the_heading_curve_peaks_at_the_seen_persons_heading(k):
    # one camera sees a person standing exactly in a grid pose (arms: the left forward, the right bent),
    # facing it, turned 60° or seen from behind: the curve's best heading is that pose's
    m = scaled_human(1.75)
    headings = np.arange(12) * np.pi / 6
    X = grid_poses(m, (0.0, 0.0), 0.95, headings)
    c = 1 * len(ARMS) + 2
    truth = X[k * len(ARMS) ** 2 + c]
    cam = StereoCamera.from_look_at((0.0, 1.4, 3.0), (0.0, 1.0, 0.0))
    P = simulate_points(m, truth, cam, np.random.default_rng(0), 800)
    score = SearchScore(m, HalfCylinderLikelihood(m, cam.centre, sigma=0.03, tau=0.10, skin="half"))
    best, poses = heading_scores(m, score, P, (0.0, 0.0), 0.95, headings)
    assert best.shape == (12,) and poses.shape == (12, m.n_dof)
    assert int(np.argmax(best)) == k
    if k in (0, 2):  # the front seen: the arms too; from behind (k = 7) the bent forearm is hidden by the body
        np.testing.assert_array_equal(poses[k], truth)
    # one call: the curve is the row-wise best of the whole grid's scores
    s = score.log_likelihood(X, P).reshape(12, -1)
    np.testing.assert_allclose(best, s.max(axis=1))


def test_parabola_peak_is_the_vertex_between_the_neighbours():
    x = np.linspace(-0.1, 0.1, 5)
    assert parabola_peak(x, -(x - 0.03) ** 2) == pytest.approx(0.03, abs=1e-12)
    assert parabola_peak(x, -(x + 0.01) ** 2) == pytest.approx(-0.01, abs=1e-12)
    assert parabola_peak(x, x) == 0.1  # the best at an end: the end
    assert parabola_peak(x, -x) == -0.1
    # the parabola through (-0.05, 0), (0, 1), (0.05, 0.999): its vertex just inside the midpoint to 0.05
    y = np.array([0.0, 0.0, 1.0, 0.999, 0.0])
    assert parabola_peak(x, y) == pytest.approx(0.05 * 0.999 / (2 * 1.001), abs=1e-12)
    # the first of equal bests (x = -0.05) and its neighbours: the vertex at -0.025, the midpoint to 0
    assert parabola_peak(x, np.array([0.0, 1.0, 1.0, 1.0, 0.0])) == pytest.approx(-0.025, abs=1e-12)


def test_sense_kept_names_what_the_tracker_gets():
    assert sense_kept("score") == "decided"
    assert sense_kept("hands") == "both kept"
    with pytest.raises(ArgumentError, match="'score' or 'hands'"):
        sense_kept("coin")


class _Still:
    def sample(self, theta_prev, rng):
        return theta_prev


class _Flat:
    def log_likelihood(self, theta, points):
        return np.zeros(len(theta))


def test_keep_both_senses_starts_half_the_particles_at_the_other_sense():
    m = scaled_human(1.75)
    a = m.zero_pose()
    a[m.dof_index("pelvis.Ty")] = 0.95
    b = a.copy()
    b[m.dof_index("pelvis.Ry")] = np.pi
    tr = Tracker(m, _Still(), _Flat(), 7, np.random.default_rng(0), a)
    keep_both_senses(tr, None)
    np.testing.assert_array_equal(tr.particles, np.repeat(a[None], 7, axis=0))
    keep_both_senses(tr, b)
    np.testing.assert_array_equal(tr.particles[:4], np.repeat(a[None], 4, axis=0))  # the start's sense first
    np.testing.assert_array_equal(tr.particles[4:], np.repeat(b[None], 3, axis=0))
    with pytest.raises(ArgumentError, match="one pose"):
        keep_both_senses(tr, np.zeros(5))


@pytest.mark.slow
def test_an_undecidable_front_and_back_keeps_both_senses():
    # a body of cylinders standing at rest, seen all round (a full skin): its front and back are the same
    # cloud, so neither sense can win; the start keeps both, half a turn apart
    m = scaled_human(1.75)
    th = m.zero_pose()
    th[m.dof_index("pelvis.Ty")] = 0.95
    th[m.dof_index("pelvis.Ry")] = 0.5
    th[m.dof_index("l_shoulder.Rz")] = 0.3
    th[m.dof_index("r_shoulder.Rz")] = -0.3
    cams = [StereoCamera.from_look_at((3 * np.sin(a), 1.4, 3 * np.cos(a)), (0.0, 1.0, 0.0))
            for a in np.arange(4) * np.pi / 2 + 0.3]
    rng = np.random.default_rng(3)
    clouds = [np.concatenate([simulate_points(m, th, c, rng, 300) for c in cams]) for _ in range(2)]
    init = initialise(clouds, rng=np.random.default_rng(0), skin="full", up="y", frames=2, refine=False)
    sense = init.diagnostics["sense"]
    assert sense["sense"] == "both kept", sense
    assert init.theta0_other is not None
    iy = m.dof_index("pelvis.Ry")
    turn = np.angle(np.exp(1j * (init.theta0_other[iy] - init.theta0[iy])))
    assert abs(abs(turn) - np.pi) < np.deg2rad(20)
