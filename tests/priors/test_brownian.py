"""The Brownian prior (a geodesic random walk on the pose manifold) and the positions the projection returns."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack.core.humans import default_human, default_motion
from artrack.core.kinematics import end_effector_positions, forward_kinematics
from artrack.filter import Tracker
from artrack.observation.likelihood import HalfCylinderLikelihood
from artrack.priors import PRIORS, BrownianPrior, ProjectedPrior, make_prior
from artrack.manifold.projection import project

SK = default_human()
MOTION = default_motion()
EE = forward_kinematics(SK, MOTION.theta)[:, SK.end_effectors]
POSE = MOTION.theta[75]


def test_registered_and_learned_like_the_projected_prior():
    assert PRIORS["brownian"] is BrownianPrior
    b = make_prior("brownian", motion=MOTION, steps=3)
    p = make_prior("projected", motion=MOTION)
    assert b.name == "brownian" and b.steps == 3
    np.testing.assert_array_equal(b.variances, p.variances)
    # every copy keeps the number of steps
    assert b.with_scales({"l_wrist": 0.5}).steps == 3 and b.with_solver("steepest").steps == 3
    with pytest.raises(ValueError, match="steps"):
        BrownianPrior(SK, p.variances, steps=0)
    with pytest.raises(ValueError, match="steps"):
        BrownianPrior(SK, p.variances, steps=1.5)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_one_step_is_the_projected_prior_bit_for_bit(backend):
    p = ProjectedPrior.from_positions(SK, EE, backend=backend)
    b = BrownianPrior.from_positions(SK, EE, backend=backend, steps=1)
    prev = np.repeat(POSE[None], 64, axis=0)
    np.testing.assert_array_equal(b.sample(prev, np.random.default_rng(7)), p.sample(prev, np.random.default_rng(7)))


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), steps=st.integers(1, 6), blow=st.floats(1.0, 50.0))
def test_walk_stays_on_the_manifold_within_the_limits(seed, steps, blow):
    b = BrownianPrior.from_positions(SK, EE, steps=steps)
    b = BrownianPrior(SK, b.variances * blow ** 2, steps=steps)
    prev = np.repeat(POSE[None], 40, axis=0)
    prev[:5] = SK.clip(prev[:5] + 10.0)  # some particles on their upper limits
    th = b.sample(prev, np.random.default_rng(seed))
    assert th.shape == prev.shape and np.all(np.isfinite(th))
    assert np.all(SK.within_limits(th, atol=0.0))


def test_spread_grows_like_the_square_root_of_time():
    # small steps in the middle of the box: the walk is then a Brownian motion to first order and the
    # end-effectors' spread after t frames is sqrt(t) times that after one frame
    b = BrownianPrior(SK, np.full(3 * SK.n_end_effectors, 1e-3 ** 2), steps=2)
    prev = np.repeat(POSE[None], 600, axis=0)
    rng = np.random.default_rng(3)
    start = end_effector_positions(SK, prev)
    spread = {}
    th = prev
    for t in range(1, 17):
        th = b.sample(th, rng)
        if t in (1, 4, 16):
            spread[t] = float(np.sqrt(np.mean(np.sum((end_effector_positions(SK, th) - start) ** 2, axis=-1))))
    assert spread[4] / spread[1] == pytest.approx(2.0, rel=0.15)
    assert spread[16] / spread[1] == pytest.approx(4.0, rel=0.15)


@pytest.mark.parametrize("method", ["lm", "steepest"])
@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_projection_positions_are_the_forward_kinematics_of_the_solution(method, backend):
    p = ProjectedPrior.from_positions(SK, EE)
    prev = np.repeat(POSE[None], 50, axis=0)
    x = p.draw_targets(prev, np.random.default_rng(1))
    res = project(SK, x, prev, method, backend=backend, want_positions=True)
    # bit for bit: the filter's weights with and without the shortcut are the same numbers
    np.testing.assert_array_equal(res.positions, forward_kinematics(SK, res.theta, backend=backend))
    plain = project(SK, x, prev, method, backend=backend)
    assert plain.positions is None
    np.testing.assert_array_equal(plain.theta, res.theta)


class _SampleOnly:
    """A prior that offers only ``sample``: the tracker then runs forward kinematics itself (the old path)."""

    def __init__(self, prior):
        self.prior = prior

    def sample(self, theta_prev, rng):
        return self.prior.sample(theta_prev, rng)


@pytest.mark.parametrize("name", ["projected", "brownian"])
def test_tracker_with_positions_from_the_prior_equals_the_plain_path(name):
    prior = make_prior(name, motion=MOTION)
    pos = forward_kinematics(SK, MOTION.theta[:6])
    lik = HalfCylinderLikelihood(SK, [0.0, 1.2, 3.0], sigma=0.1, tau=0.25)
    rng = np.random.default_rng(0)
    clouds = [pos[t][SK.bones[:, 1]] + 0.01 * rng.standard_normal((SK.n_bones, 3)) for t in range(6)]
    runs = []
    for p in (prior, _SampleOnly(prior)):
        tr = Tracker(SK, p, lik, 30, np.random.default_rng(5), MOTION.theta[0])
        runs.append([tr.step(c) for c in clouds[1:]])
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a.theta, b.theta)
        assert a.ess == b.ess and a.log_likelihood == b.log_likelihood
