"""The compiled overlap term (search/_overlap_numba.py) against its NumPy form (Overlap.depth_reference,
Overlap.charge_reference)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from artrack.core.kinematics import forward_kinematics
from artrack.errors import ArgumentError
from artrack.initialisation.start import scaled_human
from artrack.search.overlap import Overlap

T = (np.arange(5) + 0.5) / 5


def _check(ov, pos):
    np.testing.assert_allclose(ov.depth(pos), ov.depth_reference(pos), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ov.charge(pos), ov.charge_reference(pos), rtol=1e-12, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), n=st.integers(0, 40), spread=st.sampled_from([0.0, 0.3, 1.0, 2.5]),
       height=st.floats(1.0, 2.1), samples=st.integers(1, 7), tau=st.sampled_from([1e-3, 0.05, 0.1, np.inf]))
def test_the_compiled_overlap_equals_the_numpy_form_on_poses(seed, n, spread, height, samples, tau):
    rng = np.random.default_rng(seed)
    m = scaled_human(height)
    ov = Overlap(m, (np.arange(samples) + 0.5) / samples, 0.01, tau)
    theta = m.clip(m.zero_pose()[None] + rng.normal(0, spread, (n, m.n_dof)))
    _check(ov, forward_kinematics(m, theta))


def test_the_compiled_overlap_equals_the_numpy_form_on_odd_positions():
    m = scaled_human(1.7)
    ov = Overlap(m, T, 0.01, 0.10)
    rng = np.random.default_rng(2)
    pos = rng.normal(0, 0.2, (30, m.n_joints, 3))
    pos[0] = 0.0  # every bone of zero length: the segments are points
    pos[1, :] = pos[1, :1]
    pos[2, m.bones[:, 1]] = pos[2, m.bones[:, 0]]  # every bone degenerate, joints apart
    pos[3] *= 1e-9
    pos[4] *= 1e3
    _check(ov, pos)
    # samples at the ends of the axis (t = 0 and 1) and beyond the segment's ends
    ov = Overlap(m, np.array([0.0, 1.0, -0.5, 1.5]), 0.02, 0.05)
    _check(ov, pos)


def test_a_model_without_pairs_and_no_poses():
    m = scaled_human(1.7)
    ov = Overlap(m, T, 0.01, 0.10)
    assert ov.depth(np.zeros((0, m.n_joints, 3))).shape == (0, len(ov.movers), 5)
    assert ov.charge(np.zeros((0, m.n_joints, 3))).shape == (0,)
    ov.movers, ov.others = ov.movers[:0], ov.others[:0]
    ov._r, ov.rest_depth = ov._r[:0], ov.rest_depth[:0]
    pos = forward_kinematics(m, m.zero_pose()[None])
    assert ov.depth(pos).shape == (1, 0, 5) and ov.charge(pos).tolist() == [0.0]
    _check(ov, pos)


def test_positions_of_another_shape_are_an_argument_error():
    m = scaled_human(1.7)
    ov = Overlap(m, T, 0.01, 0.10)
    with pytest.raises(ArgumentError, match="positions"):
        ov.charge(np.zeros((2, m.n_joints - 1, 3)))
    with pytest.raises(ArgumentError, match="positions"):
        ov.depth(np.zeros((m.n_joints, 3)))
