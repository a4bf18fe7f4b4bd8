"""The kernels' thread count (observation/threads.py): it changes times, never numbers."""

import numba
import numpy as np
import pytest

from artrack.core.humans import default_human
from artrack.core.kinematics import forward_kinematics
from artrack.filter import Tracker
from artrack.filter.recovery import BodyPartRecovery
from artrack.observation import threads
from artrack.observation.likelihood import HalfCylinderLikelihood, log_likelihood_segments
from artrack.priors.projected import ProjectedPrior
from artrack.simulation.sensor import StereoCamera, simulate_points

HUMAN = default_human()
CAMERA = StereoCamera()


def _poses(n, seed=0, spread=0.1):
    rng = np.random.default_rng(seed)
    return HUMAN.clip(HUMAN.zero_pose() + spread * rng.standard_normal((n, HUMAN.n_dof)))


def _prior():
    return ProjectedPrior(HUMAN, np.full(3 * HUMAN.n_end_effectors, 0.03 ** 2))


def _cloud(seed=0, n=600):
    return simulate_points(HUMAN, HUMAN.zero_pose(), CAMERA, np.random.default_rng(seed), n)


def test_using_threads_sets_and_restores_the_count():
    before = numba.get_num_threads()
    with threads.using_threads(1):
        assert numba.get_num_threads() == 1
    assert numba.get_num_threads() == before
    with threads.using_threads(None):
        assert numba.get_num_threads() == before
    with threads.using_threads(10 ** 6):  # at most the pool
        assert numba.get_num_threads() == numba.config.NUMBA_NUM_THREADS
    assert numba.get_num_threads() == before


def test_small_calls_run_on_one_thread():
    assert threads.threads_for(threads.SMALL_WORK - 1) == 1
    assert threads.threads_for(threads.SMALL_WORK) is None


def test_step_threads(monkeypatch):
    pool = numba.config.NUMBA_NUM_THREADS
    assert threads.step_threads(1) == 1
    assert threads.step_threads(10 ** 6) == pool
    monkeypatch.setattr(threads, "machine_busy", lambda: True)
    assert threads.step_threads("auto") == 1
    monkeypatch.setattr(threads, "machine_busy", lambda: False)
    assert threads.step_threads("auto") == pool


def test_machine_busy_reads_the_load_average(monkeypatch):
    monkeypatch.setattr(threads, "_load_cache", [-1.0, False])
    monkeypatch.setattr(threads.os, "cpu_count", lambda: 2)
    monkeypatch.setattr(threads.os, "getloadavg", lambda: (2.6, 0.0, 0.0))
    assert threads.machine_busy()
    monkeypatch.setattr(threads, "_load_cache", [-1.0, False])
    monkeypatch.setattr(threads.os, "getloadavg", lambda: (2.4, 0.0, 0.0))
    assert not threads.machine_busy()

    def unreadable():
        raise OSError("no load average here")

    monkeypatch.setattr(threads, "_load_cache", [-1.0, False])
    monkeypatch.setattr(threads.os, "getloadavg", unreadable)
    assert not threads.machine_busy()


@pytest.mark.parametrize("skin, kappa, n", [("half", 0.0, 300), ("full", 0.0, 300), ("half", 0.002, 200),
                                            ("half", 0.0, 3)])
def test_the_kernel_gives_the_same_numbers_on_one_thread_and_on_all(skin, kappa, n):
    pos = forward_kinematics(HUMAN, _poses(n))
    a, e = HalfCylinderLikelihood(HUMAN, CAMERA.position).segments(pos)
    pts = _cloud()
    args = (a, e, HUMAN.radii, pts, CAMERA.position, 0.1, 0.25)
    kw = dict(skin=skin, depth_noise=kappa)
    with threads.using_threads(1):
        one = log_likelihood_segments(*args, **kw)
    with threads.using_threads(numba.config.NUMBA_NUM_THREADS):
        every = log_likelihood_segments(*args, **kw)
    np.testing.assert_array_equal(one, every)
    # and the compiled kernel still agrees with the plain reference
    np.testing.assert_allclose(every, log_likelihood_segments(*args, backend="numpy", **kw), rtol=1e-9, atol=1e-9)


def test_a_filter_with_layers_and_the_recovery_is_bit_identical_for_every_thread_count():
    lik = HalfCylinderLikelihood(HUMAN, CAMERA.position, sigma=0.1, tau=0.25)
    target = HUMAN.zero_pose().copy()
    target[HUMAN.dof_index("l_shoulder.Rx")] = -0.8
    clouds = [simulate_points(HUMAN, target, CAMERA, np.random.default_rng(t), 400) for t in range(3)]

    def run(n_threads):
        tr = Tracker(HUMAN, _prior(), lik, 60, np.random.default_rng(3), HUMAN.zero_pose(),
                     layers=3, recovery=BodyPartRecovery(HUMAN, lik, n=6, layers=2), threads=n_threads)
        return np.array([tr.step(P).theta for P in clouds])

    np.testing.assert_array_equal(run(1), run(numba.config.NUMBA_NUM_THREADS))


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "many"])
def test_bad_thread_counts_are_argument_errors(bad):
    from artrack.errors import ArgumentError

    with pytest.raises(ArgumentError, match="threads"):
        Tracker(HUMAN, _prior(), HalfCylinderLikelihood(HUMAN, CAMERA.position), 4,
                np.random.default_rng(0), threads=bad)
