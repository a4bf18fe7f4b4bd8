"""Body-part recovery within a frame (models/recovery.py) and its injection into the filter."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack.core.humans import default_human
from artrack.core.kinematics import forward_kinematics
from artrack.errors import ArgumentError
from artrack.filter import Tracker
from artrack.observation.likelihood import HalfCylinderLikelihood
from artrack.search.limbs import grouped_anneal
from artrack.filter.recovery import HEADING_TURNS, LIMB_STEP, ROOT_STEP, TORSO_STEP, BodyPartRecovery
from artrack.simulation.sensor import StereoCamera, simulate_points

HUMAN = default_human()
CAMERA = StereoCamera()  # 3 m in front, chest height


def _pose(**angles):
    th = HUMAN.zero_pose().copy()
    for name, v in angles.items():
        th[HUMAN.dof_index(name.replace("__", "."))] = v
    return th


def _cloud(theta, seed=0, n=800):
    return simulate_points(HUMAN, theta, CAMERA, np.random.default_rng(seed), n)


def _lik():
    return HalfCylinderLikelihood(HUMAN, CAMERA.position, sigma=0.03, tau=0.1)


def test_groups_are_the_torso_and_the_four_limbs():
    r = BodyPartRecovery(HUMAN, _lik())
    names = {k: [HUMAN.dof_names[d] for d in v] for k, v in r.groups.items()}
    assert list(names) == ["torso", "left arm", "right arm", "left leg", "right leg"]
    assert names["torso"] == list(HUMAN.dof_names[:12])  # pelvis (6), spine (3), neck (3)
    assert names["left arm"] == ["l_shoulder.Rz", "l_shoulder.Rx", "l_shoulder.Ry", "l_elbow.Rx"]
    assert names["right leg"] == ["r_hip.Rz", "r_hip.Rx", "r_hip.Ry", "r_knee.Rx"]
    # every DoF is in exactly one group
    assert sorted(np.concatenate(list(r.groups.values())).tolist()) == list(range(HUMAN.n_dof))


def test_steps_are_per_kind_and_scale_with_the_frame_time():
    r30 = BodyPartRecovery(HUMAN, _lik())
    r120 = BodyPartRecovery(HUMAN, _lik(), frame_time=1 / 120)
    assert r30.step[HUMAN.dof_index("pelvis.Tx")] == ROOT_STEP
    assert r30.step[HUMAN.dof_index("spine.Rx")] == TORSO_STEP
    assert r30.step[HUMAN.dof_index("r_knee.Rx")] == LIMB_STEP
    np.testing.assert_allclose(r120.step, r30.step / 4)


def test_n_inject_is_a_count_at_most_every_particle():
    assert [BodyPartRecovery(HUMAN, _lik()).n_inject(n) for n in (1, 10, 500)] == [1, 1, 1]
    assert [BodyPartRecovery(HUMAN, _lik(), inject=3).n_inject(n) for n in (1, 2, 10)] == [1, 2, 3]


def test_a_gain_below_the_penalty_keeps_the_pose():
    old = _pose(l_shoulder__Rz=0.3, r_shoulder__Rz=-0.2)
    pts = _cloud(_pose(l_shoulder__Rz=0.6, r_shoulder__Rz=-0.5))
    lik = _lik()
    start = float(lik.log_likelihood(old[None], pts)[0])
    r = BodyPartRecovery(HUMAN, lik, penalty=1e6)
    theta, score = r.search(old, pts, np.random.default_rng(0))
    np.testing.assert_array_equal(theta, old)
    assert score == start and r.last_report["left arm"] > 0  # it found better, but not 4 million nats better


@pytest.mark.parametrize("kw, word", [({"n": 1}, "n >= 2"), ({"layers": 0}, "layers >= 1"),
                                      ({"inject": 0}, "inject"), ({"inject": 1.5}, "inject"),
                                      ({"penalty": -1.0}, "penalty"), ({"penalty": float("nan")}, "penalty"),
                                      ({"frame_time": 0.0}, "frame_time"), ({"n": 2.5}, "n >= 2"),
                                      ({"torso": "first"}, "torso must be one of before, after, off"),
                                      ({"heading_turns": (0.3, float("nan"))}, "heading_turns must be finite"),
                                      ({"heading_turns": ("left",)}, "heading_turns must be numbers"),
                                      ({"turn_margin": -1.0}, "turn_margin"), ({"turn_margin": "1"}, "turn_margin")])
def test_bad_arguments_name_what_is_wrong(kw, word):
    with pytest.raises(ArgumentError, match=word):
        BodyPartRecovery(HUMAN, _lik(), **kw)
    with pytest.raises(TypeError):
        BodyPartRecovery("not a skeleton", _lik())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_limbs_that_moved_fast_are_found_again(seed):
    # the truth: both arms raised sideways 0.3 rad further, the filter's best particle still at the old
    # pose — more than the annealed layers of a learned prior reach in a frame
    old = _pose(l_shoulder__Rz=0.3, r_shoulder__Rz=-0.2)
    new = _pose(l_shoulder__Rz=0.6, r_shoulder__Rz=-0.5)
    pts = _cloud(new)
    lik = _lik()
    r = BodyPartRecovery(HUMAN, lik, torso="off")  # the limbs' search alone
    before = float(lik.log_likelihood(old[None], pts)[0])
    theta, score = r.search(old, pts, np.random.default_rng(seed))
    assert score > before and np.isclose(score, lik.log_likelihood(theta[None], pts)[0])
    assert r.last_report["start"] == before and r.last_report["end"] == score
    assert r.last_report["left arm"] > 0 and r.last_report["right arm"] > 0
    P, T, O = (forward_kinematics(HUMAN, x[None])[0] for x in (theta, new, old))
    for j in ("l_wrist", "r_wrist"):
        i = HUMAN.joint_names.index(j)
        assert np.linalg.norm(P[i] - T[i]) < 0.5 * np.linalg.norm(O[i] - T[i])


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), offset=st.floats(-0.6, 0.6))
def test_the_search_never_ends_worse_than_it_started(seed, offset):
    truth = _pose(r_shoulder__Rz=-0.3, l_hip__Rx=-0.3)
    start = truth.copy()
    start[HUMAN.dof_index("r_shoulder.Rx")] += offset
    start[HUMAN.dof_index("pelvis.Tx")] += 0.05
    pts = _cloud(truth, seed)
    lik = _lik()
    theta, score = BodyPartRecovery(HUMAN, lik, n=6, layers=2).search(start, pts, np.random.default_rng(seed))
    assert score >= float(lik.log_likelihood(start[None], pts)[0])
    assert HUMAN.within_limits(theta, atol=1e-12)


def test_grouped_anneal_takes_a_mask_per_group():
    pts = _cloud(_pose(l_elbow__Rx=-1.0))
    X = np.tile(HUMAN.zero_pose()[None, None, :], (2, 8, 1))  # (2, 8, D)
    X[:, 1:] += 0.1 * np.random.default_rng(0).standard_normal(X[:, 1:].shape)
    mask = np.zeros((2, HUMAN.n_dof), bool)
    mask[0, HUMAN.dof_index("l_elbow.Rx")] = True
    mask[1, HUMAN.dof_index("r_elbow.Rx")] = True
    out = grouped_anneal(HUMAN, _lik(), pts, X, np.random.default_rng(1), 3, mask)
    assert out.shape == (2, HUMAN.n_dof)
    with pytest.raises(ValueError, match="mask"):
        grouped_anneal(HUMAN, _lik(), pts, X, np.random.default_rng(1), 3, np.zeros((3, HUMAN.n_dof), bool))


# ----------------------------------------------------------------------------- the filter's injection
class FixedRecovery:
    """Always proposes ``theta`` with log-likelihood ``score``; records what it was asked."""

    def __init__(self, theta, score, m=2):
        self.theta, self.score, self.m, self.asked = theta, score, m, []

    def n_inject(self, n):
        return self.m

    def search(self, theta, points, rng, score, motion):
        self.asked.append((theta.copy(), score, motion))
        return self.theta, self.score


class TableLikelihood:
    """log p of particle i is ``values[i]`` (the filter's logic, not a skin)."""

    def __init__(self, values):
        self.values = np.asarray(values, float)

    def log_likelihood(self, theta, points):
        return self.values[: len(theta)].copy()


class Still:
    def sample(self, theta_prev, rng):
        return np.array(theta_prev, copy=True)


def test_the_recovered_pose_replaces_the_worst_particles_with_its_likelihood():
    values = [-5.0, -1.0, -9.0, -3.0, np.nan, -2.0]
    target = HUMAN.zero_pose() + 0.01
    rec = FixedRecovery(target, 0.0, m=2)
    tr = Tracker(HUMAN, Still(), TableLikelihood(values), 6, np.random.default_rng(0), ess_threshold=0.01,
                 recovery=rec)
    tr.particles = tr.particles + np.arange(6)[:, None] * 1e-3
    before = tr.particles.copy()
    tr.step(POINTS := np.zeros((4, 3)))
    assert len(rec.asked) == 1
    np.testing.assert_allclose(rec.asked[0][0], before[1])  # the search starts from the best particle
    assert rec.asked[0][1] == -1.0
    # the NaN particle (invalid) and the lowest (-9) are replaced
    np.testing.assert_allclose(tr.particles[[4, 2]], [target, target])
    np.testing.assert_allclose(tr.particles[[0, 1, 3, 5]], before[[0, 1, 3, 5]])
    logw = np.array([-5.0, -1.0, 0.0, -3.0, 0.0, -2.0])
    np.testing.assert_allclose(tr.weights, np.exp(logw) / np.exp(logw).sum())
    assert tr.recovered == 1 and POINTS.shape == (4, 3)
    assert rec.asked[0][2] is None  # no motion yet: only the initial pose came before
    first = tr.previous_thetas[-1].copy()
    tr.step(POINTS)
    np.testing.assert_allclose(rec.asked[1][2], first - HUMAN.zero_pose())  # the estimate's last step


def test_no_injection_when_the_search_is_not_better_and_none_without_points():
    rec = FixedRecovery(HUMAN.zero_pose() + 0.01, -1.5)
    tr = Tracker(HUMAN, Still(), TableLikelihood([-5.0, -1.0, -9.0]), 3, np.random.default_rng(0),
                 ess_threshold=0.01, recovery=rec)
    before = tr.particles.copy()
    tr.step(np.zeros((4, 3)))
    np.testing.assert_array_equal(tr.particles, before)
    tr.step(np.zeros((0, 3)))  # a frame without points carries no evidence: nothing to search against
    assert len(rec.asked) == 1 and tr.recovered == 0


def test_injected_particles_keep_the_best_particles_state():
    class WithState(Still):
        def init_state(self, particles, rng):
            return np.arange(len(particles), dtype=float)[:, None] * np.ones((1, 2))

        def sample_state(self, theta_prev, state, rng):
            return np.array(theta_prev, copy=True), state

    tr = Tracker(HUMAN, WithState(), TableLikelihood([-5.0, -1.0, -9.0, -3.0]), 4, np.random.default_rng(0),
                 ess_threshold=0.01, recovery=FixedRecovery(HUMAN.zero_pose(), 0.0, m=1))
    tr.step(np.zeros((3, 3)))
    np.testing.assert_array_equal(tr.state[:, 0], [0.0, 1.0, 1.0, 3.0])


def test_a_single_particle_is_replaced_by_a_better_pose():
    target = HUMAN.zero_pose() + 0.02
    tr = Tracker(HUMAN, Still(), TableLikelihood([-4.0]), 1, np.random.default_rng(0),
                 recovery=FixedRecovery(target, 0.0))
    est = tr.step(np.zeros((3, 3)))
    np.testing.assert_allclose(est.theta, HUMAN.clip(target[None])[0])


def test_a_recovery_without_its_methods_is_a_type_error():
    with pytest.raises(TypeError, match="recovery"):
        Tracker(HUMAN, Still(), TableLikelihood([0.0]), 1, np.random.default_rng(0), recovery=object())


def test_recovery_keeps_a_track_on_a_fast_arm():
    """A real skin and prior: the arm rises sideways 0.2 rad a frame, the prior's spread is 0.02 rad."""
    lik = _lik()

    class Walk:
        def sample(self, theta_prev, rng):
            return HUMAN.clip(theta_prev + 0.02 * rng.standard_normal(theta_prev.shape) * (HUMAN.dof_kind == 0))

    i = HUMAN.dof_index("l_shoulder.Rz")
    poses = [_pose(l_shoulder__Rz=0.2 * t) for t in range(7)]
    clouds = [_cloud(p, seed=t) for t, p in enumerate(poses)]
    err = {}
    for rec in (None, BodyPartRecovery(HUMAN, lik)):
        tr = Tracker(HUMAN, Walk(), lik, 60, np.random.default_rng(3), poses[0], recovery=rec)
        est = tr.run(clouds[1:])
        err[rec is None] = abs(est[-1].theta[i] - poses[-1][i])
    # 0.44 rad behind after six frames, against 1.06 without (0.15 when the torso is not searched first:
    # moving the torso explains part of a misplaced arm's points, see BodyPartRecovery's torso option)
    assert err[False] < 0.5 and err[True] > 2 * err[False]


def test_heading_turns_are_about_the_roots_vertical_and_scale_with_the_frame_time():
    r30 = BodyPartRecovery(HUMAN, _lik())
    r120 = BodyPartRecovery(HUMAN, _lik(), frame_time=1 / 120)
    assert HUMAN.dof_names[r30.heading] == "pelvis.Ry"
    np.testing.assert_allclose(r30.turns, HEADING_TURNS)
    np.testing.assert_allclose(r120.turns, np.array(HEADING_TURNS) / 4)
    assert BodyPartRecovery(HUMAN, _lik(), heading_turns=()).turns.size == 0


def _turned(seed=0):
    """The best particle facing the camera, the truth turned 0.45 rad about the vertical in one frame (a
    spin): ``(old, new, heading DoF, cloud of new)``."""
    old = _pose(l_shoulder__Rz=0.3, r_shoulder__Rz=-0.3)
    new = old.copy()
    h = HUMAN.dof_index("pelvis.Ry")
    new[h] += 0.45
    return old, new, h, _cloud(new, seed)


@pytest.mark.parametrize("seed", [0, 1])
def test_a_person_who_turned_fast_is_found_again(seed):
    # the torso's step (0.05 rad) cannot reach the turned truth, a start turned by 0.3 or 0.6 rad can
    old, new, h, pts = _turned(seed)
    lik = _lik()
    found = {}
    for turns in ((), None):
        r = BodyPartRecovery(HUMAN, lik, heading_turns=turns)
        theta, score = r.search(old, pts, np.random.default_rng(seed))
        found[turns is None] = abs(theta[h] - new[h])
    assert found[True] < 0.2 < 0.3 < found[False]  # measured: 0.02-0.13 against 0.33-0.39 (seeds 0-4)


def test_the_torso_is_also_searched_from_its_motion_continued():
    # the person keeps turning at 0.25 rad a frame; no fixed turn reaches 0.5 from 0.25 ahead of the start
    # better than the motion does, and the search starts there (heading_turns=() isolates the motion)
    h = HUMAN.dof_index("pelvis.Ry")
    old = _pose()
    old[h] = 0.25
    new = _pose()
    new[h] = 0.5
    pts = _cloud(new)
    lik = _lik()
    # every point (max_points=None): the start itself, not the share's noise on this sharp likelihood, is tested
    r = BodyPartRecovery(HUMAN, lik, heading_turns=(), max_points=None)
    motion = np.zeros(HUMAN.n_dof)
    motion[h] = 0.25
    without, _ = r.search(old, pts, np.random.default_rng(0))
    with_motion, _ = r.search(old, pts, np.random.default_rng(0), motion=motion)
    assert abs(with_motion[h] - new[h]) < 0.05 < abs(without[h] - new[h])


def test_a_turn_that_gains_less_than_the_margin_is_not_taken():
    # the same fast turn as above, but a margin no turn can reach: the plain refit's heading is kept
    old, new, h, pts = _turned()
    lik = _lik()
    plain, _ = BodyPartRecovery(HUMAN, lik, heading_turns=()).search(old, pts, np.random.default_rng(0))
    r = BodyPartRecovery(HUMAN, lik, turn_margin=1e9)
    assert r.turn_margin == 1e9
    kept, _ = r.search(old, pts, np.random.default_rng(0))
    assert abs(kept[h] - new[h]) > 0.3 and abs(plain[h] - new[h]) > 0.3


def test_a_torso_turned_under_limbs_that_stayed_is_found_with_kept_turns():
    # the limbs were already fitted to the points (the filter's arms and legs point where the person's do)
    # but the torso lags 0.45 rad behind: a turned start that keeps the limbs' world rotations reaches it,
    # a rigid one carries the limbs off the points and loses (measured, seeds 0-4: 0.05-0.14 rad off kept,
    # 0.15-0.39 rigid)
    from artrack.core.euler import keep_world_rotations

    old = _pose(l_shoulder__Rz=0.9, r_shoulder__Rz=-0.9, l_elbow__Rx=-1.0, l_hip__Rx=-0.4)
    h = HUMAN.dof_index("pelvis.Ry")
    new = old.copy()
    new[h] += 0.45
    new = keep_world_rotations(HUMAN, old, new, ("l_shoulder", "r_shoulder", "l_hip", "r_hip"))
    for seed in (0, 3):
        pts = _cloud(new, seed)
        off = {}
        for mode in ("rigid", "kept"):
            r = BodyPartRecovery(HUMAN, _lik(), turn_limbs=mode, max_points=None)  # the modes, on every point
            theta, _ = r.search(old, pts, np.random.default_rng(seed))
            off[mode] = abs(theta[h] - new[h])
            if mode == "kept":  # the turned torso won, and still won once the limbs of both were refitted
                assert r.last_report["turned"] is True
        assert off["kept"] < 0.1 < 0.3 < off["rigid"]


def test_turn_limbs_modes_and_the_limbs_they_keep():
    r = BodyPartRecovery(HUMAN, _lik(), turn_limbs="both")
    assert r.limb_roots == ("l_shoulder", "r_shoulder", "l_hip", "r_hip")
    with pytest.raises(ArgumentError, match="turn_limbs must be one of rigid, kept, both"):
        BodyPartRecovery(HUMAN, _lik(), turn_limbs="loose")
