"""The likelihood kernel's set-up (``_prepare``) against its plain reference (``_prepare_reference``): the same
outputs, bit for bit, and so the same log-likelihoods, on human-like calls (particles spread around a pose of
the default human, a simulated cloud of it) and on random scenes with their edge cases (one particle, one
point, degenerate bones, a camera on a bone's axis line, duplicate particles, the full skin, ray gains); the
candidate search against the reference's binary search; the wrapper's cheaper input checks and segment gather
against what they replaced."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from artrack.core.humans import default_human
from artrack.core.kinematics import forward_kinematics
from artrack.observation import _likelihood_numba as lk
from artrack.observation import _pruning_numba as pr
from artrack.observation.head import skin_segments
from artrack.errors import ArgumentError
from artrack.observation.likelihood import _check_inputs, ray_gains, unit_rays
from artrack.simulation.sensor import StereoCamera, simulate_points

SIGMA = 0.03
TAU = 0.10


def _same(x, y):
    """Equal shapes, dtypes and bytes (so -0.0 differs from 0.0 and a NaN equals itself)."""
    x, y = np.asarray(x), np.asarray(y)
    return x.shape == y.shape and x.dtype == y.dtype and np.array_equal(x.view(np.uint8), y.view(np.uint8))


def _contiguous(*arrays):
    """Writable C-contiguous copies (one compiled signature for every case: a read-only array, such as a
    skeleton's radii, would compile the kernels again)."""
    return [np.array(a, dtype=np.float64, order="C") for a in arrays]


def _check(starts, ends, radii, points, cam, gain=None, ntask=1, full=False):
    """Both set-ups on one call: every output identical (the candidates up to ``ncand``), then the kernel's
    log-likelihoods from each identical."""
    starts, ends, radii, points, cam = _contiguous(starts, ends, radii, points, cam)
    K = len(points)
    taus = np.full(K, TAU) if gain is None else TAU * np.sqrt(1.0 + gain)
    ref = pr._prepare_reference(starts, ends, radii, points, cam, taus, ntask, full)
    new = pr._prepare(starts, ends, radii, points, cam, taus, ntask, full)
    for name, x, y in zip(("pts", "P", "order", "ncand"), ref[:4], new[:4]):
        assert _same(x, y), name
    ncand = ref[3]
    for k in range(K):
        assert _same(ref[4][k, :ncand[k]], new[4][k, :ncand[k]]), ("cand_bone", k)
        assert _same(ref[5][k, :ncand[k]], new[5][k, :ncand[k]]), ("cand_first", k)
    outs = []
    for pts, P, order, nc, cb, cf in (ref, new):
        out = np.empty(len(starts))
        if gain is None:
            lk._kernel(P, radii, pts, nc, cb, cf, order, TAU * TAU, -0.5 / SIGMA ** 2, out)
        else:
            rays = unit_rays(points, cam)
            lk._kernel_ray(P, radii, pts, rays, gain, nc, cb, cf, order, TAU * TAU, -0.5 / SIGMA ** 2, out, lk._RAY_CONSTS)
        outs.append(out)
    assert _same(outs[0], outs[1])
    return ref


@pytest.fixture(scope="module")
def human():
    """The default human at one pose, a simulated cloud of it (1300 points) and its camera."""
    sk = default_human()
    rng = np.random.default_rng(0)
    th0 = sk.zero_pose().copy()
    th0[sk.dof_index("pelvis.Ty")] = 0.95
    th0 = sk.clip(th0 + np.r_[np.zeros(6), rng.normal(0, 0.3, sk.n_dof - 6)])
    cam = StereoCamera.looking_at(forward_kinematics(sk, th0[None])[0], sk.joint_names)
    pts = simulate_points(sk, th0, cam, rng, n_points=1300)
    assert len(pts) == 1300
    return sk, th0, pts, cam.centre


def _particles(human, n, spread, seed):
    sk, th0, _, _ = human
    rng = np.random.default_rng(seed)
    th = sk.clip(th0 + rng.normal(0, spread, (n, sk.n_dof)))
    return skin_segments(sk, forward_kinematics(sk, th))


@pytest.mark.parametrize("n", [1, 2, 7, 96, 500])
@pytest.mark.parametrize("k", [1, 50, 1300])
def test_human_calls_are_identical(human, n, k):
    sk, _, cloud, cam = human
    a, e = _particles(human, n, 0.05, seed=n * 7 + k)
    pts = cloud[:k]
    gain = ray_gains(pts, cam, 0.004, SIGMA)
    for ntask in sorted({1, min(2, n), min(3, n)}):
        _check(a, e, sk.radii, pts, cam, ntask=ntask)
    _check(a, e, sk.radii, pts, cam, full=True)
    _check(a, e, sk.radii, pts, cam, gain=gain)


@pytest.mark.parametrize("spread", [0.0, 0.01, 0.2, 1.0])
def test_human_calls_at_every_spread_are_identical(human, spread):
    """From all particles at one pose (every δ = 0) to a wide cloud of poses (little pruning)."""
    sk, _, cloud, cam = human
    a, e = _particles(human, 168, spread, seed=3)
    ref = _check(a, e, sk.radii, cloud, cam)
    if spread == 0.2:
        firsts = np.concatenate([ref[5][k, :ref[3][k]] for k in range(len(cloud))])
        assert 0 < np.count_nonzero(firsts) < firsts.size  # both the i = 0 look and the search are used


def test_duplicate_particles_degenerate_bones_and_a_camera_on_an_axis_are_identical(human):
    """Resampled (repeated) particles tie in the sort; zero-length bones carry no skin; a camera on a bone's
    axis line sees it all."""
    sk, _, cloud, _ = human
    a, e = _particles(human, 40, 0.05, seed=11)
    a = np.concatenate([a, a[:10], a[:10]])
    e = np.concatenate([e, e[:10], e[:10]])
    e[::3, 2] = a[::3, 2]                    # bone 2 degenerate in every third particle
    e[:, 5] = a[:, 5]                        # bone 5 degenerate everywhere
    axis = e[0, 0] - a[0, 0]
    cam = a[0, 0] + 4.0 * axis              # on particle 0's bone 0 axis line
    for full in (False, True):
        for ntask in (1, 4):
            _check(a, e, sk.radii, cloud[:300], cam, ntask=ntask, full=full)


def _random_scene(rng, n, b, k):
    """n particles around one pose of b random bones (some degenerate, some particles repeated), k points
    near the bones or anywhere, a camera centre."""
    a0 = rng.uniform(-1, 1, (b, 3))
    e0 = a0 + rng.normal(0, 0.4, (b, 3))
    scale = rng.choice([0.0, 0.01, 0.1, 1.0]) * rng.uniform(0, 2, (n, 1, 1))
    a = a0 + scale * rng.normal(0, 1, (n, b, 3))
    e = e0 + scale * rng.normal(0, 1, (n, b, 3))
    if n > 1 and rng.random() < 0.3:
        a[-1], e[-1] = a[0], e[0]
    bad = rng.random((n, b)) < 0.1
    e[bad] = a[bad]
    radii = rng.uniform(0.0, 0.2, b)
    near = rng.integers(0, b, k)
    t = rng.uniform(-0.2, 1.2, (k, 1))
    pts = a0[near] + t * (e0[near] - a0[near]) + rng.normal(0, 0.1, (k, 3))
    far = rng.random(k) < 0.2
    pts[far] = rng.uniform(-3, 3, (far.sum(), 3))
    return a, e, radii, pts, rng.uniform(-4, 4, 3)


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2 ** 31), n=st.integers(1, 40), b=st.integers(1, 6), k=st.integers(1, 80),
       ntask=st.integers(1, 5), full=st.booleans(), rays=st.booleans())
def test_random_scenes_are_identical(seed, n, b, k, ntask, full, rays):
    rng = np.random.default_rng(seed)
    a, e, radii, pts, cam = _random_scene(rng, n, b, k)
    gain = ray_gains(pts, cam, rng.uniform(0.001, 0.05), SIGMA) if rays and not full else None
    _check(a, e, radii, pts, cam, gain=gain, ntask=min(ntask, n), full=full)


@pytest.mark.parametrize("n, k", [(1, 1), (2, 1), (1, 3), (9, 1)])
def test_smallest_calls_are_identical(n, k):
    rng = np.random.default_rng(n * 10 + k)
    for _ in range(20):
        _check(*_random_scene(rng, n, int(rng.integers(1, 4)), k))


def test_points_far_from_every_bone_have_no_candidates():
    rng = np.random.default_rng(5)
    a, e, radii, _, cam = _random_scene(rng, 30, 4, 1)
    pts = rng.uniform(50, 60, (20, 3))
    ref = _check(a, e, radii, pts, cam)
    assert np.all(ref[3] == 0)


def _search_reference(thr, runmax):
    """The reference's candidate search, in plain Python: (ncand, [bones], [first positions]) per point."""
    B, K = thr.shape
    N = runmax.shape[1]
    out = []
    for k in range(K):
        bones, firsts = [], []
        for b in range(B):
            t = thr[b, k]
            if t > runmax[b, N - 1]:
                continue
            lo, hi = 0, N - 1
            while lo < hi:
                mid = (lo + hi) // 2
                if runmax[b, mid] >= t:
                    hi = mid
                else:
                    lo = mid + 1
            bones.append(b)
            firsts.append(lo)
        out.append((bones, firsts))
    return out


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2 ** 31), n=st.one_of(st.integers(1, 40), st.integers(pr._BUCKETS_FROM - 2, 400)),
       b=st.integers(1, 5), k=st.integers(1, 30), digits=st.sampled_from([1, 3, 12]))
def test_candidate_search_matches_the_reference_search(seed, n, b, k, digits):
    """Thresholds at runmax's values (ties), below, above, NaN (coordinates whose squares overflow) and ±inf;
    runmax with plateaus, zeros, values crowded near its top, N = 1 included; with and without buckets."""
    rng = np.random.default_rng(seed)
    d = np.round(rng.exponential(1.0, (b, n)), digits) * (rng.random((b, n)) < 0.7)
    runmax = np.maximum.accumulate(d, axis=1)
    if rng.random() < 0.3:
        runmax[0] = 0.0                      # one bone with an empty range
    if rng.random() < 0.3:
        runmax = np.sqrt(np.sqrt(runmax))    # crowded near the top
    thr = rng.normal(0.5, 1.0, (b, k))
    at = rng.random((b, k)) < 0.4
    rows = np.nonzero(at)[0]
    thr[at] = runmax[rows, rng.integers(0, n, rows.size)]
    thr[rng.random((b, k)) < 0.1] = np.nan
    thr[rng.random((b, k)) < 0.05] = np.inf
    thr[rng.random((b, k)) < 0.05] = -np.inf
    ncand, cand_bone, cand_first = pr._candidates(thr, runmax)
    for kk, (bones, firsts) in enumerate(_search_reference(thr, runmax)):
        assert ncand[kk] == len(bones)
        assert cand_bone[kk, :ncand[kk]].tolist() == bones
        assert cand_first[kk, :ncand[kk]].tolist() == firsts


def test_the_skin_segments_are_the_bones_end_points_contiguous(human):
    sk = human[0]
    pos = forward_kinematics(sk, human[1][None] + np.zeros((5, 1)))
    a, e = skin_segments(sk, pos)
    assert _same(a, pos[:, sk.bones[:, 0]]) and _same(e, pos[:, sk.bones[:, 1]])
    assert a.flags.c_contiguous and e.flags.c_contiguous
    a1, e1 = skin_segments(sk, pos[0])
    assert _same(a1, a[:1]) and _same(e1, e[:1])


def _old_verdict(starts, ends, radii, points, cam):
    """The checks of ``_check_inputs`` as they were written (np.any / np.all): which one fails, or None."""
    if np.any(~np.isfinite(radii)) or np.any(radii < 0):
        return "radii"
    if not np.all(np.isfinite(points)):
        return "points"
    if not (np.all(np.isfinite(starts)) and np.all(np.isfinite(ends))):
        return "bone end points"
    if not np.all(np.isfinite(cam)):
        return "camera_centre"
    return None


@pytest.mark.parametrize("seed", range(40))
def test_input_checks_accept_and_reject_as_before(seed):
    rng = np.random.default_rng(seed)
    n, b, k = int(rng.integers(1, 4)), int(rng.integers(0, 4)), int(rng.integers(0, 5))
    arrays = [rng.normal(size=(n, b, 3)), rng.normal(size=(n, b, 3)), rng.uniform(0, 0.2, b),
              rng.normal(size=(k, 3)), rng.normal(size=3)]
    specials = [np.nan, np.inf, -np.inf, -0.0, -1e-300, 0.0, 1e308]
    for _ in range(int(rng.integers(0, 3))):
        x = arrays[int(rng.integers(0, 5))]
        if x.size:
            x.flat[int(rng.integers(0, x.size))] = specials[int(rng.integers(0, len(specials)))]
    expected = _old_verdict(*arrays)
    if expected is None:
        _check_inputs(*arrays, SIGMA, TAU)
    else:
        with pytest.raises(ArgumentError, match=expected):
            _check_inputs(*arrays, SIGMA, TAU)
