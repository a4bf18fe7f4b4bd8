"""The three priors: limits, exact truncation, spatial spread, J⁺, logpdf normalisation, learning."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from artrack.core.humans import default_human, default_motion
from artrack.core.kinematics import end_effector_jacobian, forward_kinematics, spatial_covariance
from artrack.viz.samples import hand_spread, sample_spread
from artrack.priors import (PRIORS, AngularPrior, BrownianPrior, Prior, ProjectedPrior, TangentPrior,
                                   make_prior)
from artrack.core.skeleton import ROTATION, Skeleton

from ..conftest import needs_data

SK = default_human()
MOTION = default_motion()
L = SK.n_end_effectors
POSE = MOTION.theta[75]


def _priors():
    return {"angular": AngularPrior.from_angles(SK, MOTION.theta),
            "projected": ProjectedPrior.from_positions(SK, forward_kinematics(SK, MOTION.theta)[:, SK.end_effectors]),
            "tangent": TangentPrior.from_positions(SK, forward_kinematics(SK, MOTION.theta)[:, SK.end_effectors]),
            "brownian": BrownianPrior.from_positions(SK, forward_kinematics(SK, MOTION.theta)[:, SK.end_effectors])}


PRI = _priors()


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), name=st.sampled_from(sorted(PRIORS)), blow=st.floats(1.0, 200.0))
def test_samples_within_limits(seed, name, blow):
    rng = np.random.default_rng(seed)
    p = PRI[name]
    p = type(p)(p.skeleton, p.variances * blow ** 2)  # much wider than learned: the box must bite
    # start some particles exactly on their limits
    th = np.repeat(POSE[None], 20, axis=0)
    e = SK.dof_index("l_elbow.Rx")
    th[:10, e] = SK.upper[e]
    out = p.sample(th, rng)
    assert out.shape == th.shape
    assert np.all(SK.within_limits(out, atol=0.0))
    assert isinstance(p, Prior)


def test_angular_is_exact_truncated_gaussian():
    e = SK.dof_index("l_elbow.Rx")
    var = np.full(SK.n_dof, 1e-4)
    var[e] = 0.2 ** 2
    p = AngularPrior(SK, var)
    th = np.repeat(POSE[None], 20000, axis=0)
    th[:, e] = SK.upper[e] - 0.05
    s = p.sample(th, np.random.default_rng(0))[:, e]
    a, b = (SK.lower[e] - th[0, e]) / 0.2, (SK.upper[e] - th[0, e]) / 0.2
    ref = stats.truncnorm(a, b, loc=th[0, e], scale=0.2)
    assert np.mean(s == SK.upper[e]) == 0.0  # no clamped mass on the limit
    assert stats.kstest(s, ref.cdf).pvalue > 1e-3
    assert s.mean() == pytest.approx(ref.mean(), abs=4 * ref.std() / np.sqrt(len(s)))


def test_angular_spread_grows_along_chains():
    p = PRI["angular"]
    s = p.sample(np.repeat(POSE[None], 4000, axis=0), np.random.default_rng(1))
    spread = dict(zip(SK.end_effector_names, sample_spread(SK, s)))
    for side in "lr":
        assert spread[f"{side}_wrist"] > spread[f"{side}_elbow"] > spread[f"{side}_shoulder"]
        assert spread[f"{side}_ankle"] > spread[f"{side}_knee"] > spread[f"{side}_hip"]
    assert spread["head"] > spread["neck"]


def test_angular_covariance_matches_linearisation():
    var = np.full(SK.n_dof, 1e-6)
    p = AngularPrior(SK, var)
    n = 20000
    s = p.sample(np.repeat(POSE[None], n, axis=0), np.random.default_rng(2))
    P = forward_kinematics(SK, s)[:, SK.end_effectors].reshape(n, -1)
    emp = np.cov(P, rowvar=False)
    lin = spatial_covariance(SK, POSE, var)
    # sampling error of a covariance entry: ~ sqrt((C_ii C_jj + C_ij²) / n)
    d = np.sqrt(np.diag(lin))
    tol = 5 * np.sqrt((np.outer(d, d) ** 2 + lin ** 2) / n) + 1e-12
    assert np.all(np.abs(emp - lin) <= tol)


def test_tangent_sample_is_theta_plus_pinv_w():
    # straight arms (rank-deficient J) included; damping 0 gives the Moore–Penrose pseudo-inverse
    th = np.repeat(POSE[None], 6, axis=0)
    th[3:] = MOTION.theta[0]
    for damping in (0.0, 0.02):
        p = TangentPrior(SK, PRI["tangent"].variances, damping=damping)
        _, info = p.sample(th, np.random.default_rng(3), return_info=True)
        _, J = end_effector_jacobian(SK, th)
        if damping == 0:
            Jp = np.linalg.pinv(J, rcond=1e-10)
        else:
            Jp = np.linalg.solve(np.einsum("nid,nie->nde", J, J) + damping ** 2 * np.eye(SK.n_dof),
                                 np.swapaxes(J, 1, 2))
        np.testing.assert_allclose(info["unclipped"], th + np.einsum("ndi,ni->nd", Jp, info["w"]), atol=1e-9)
        np.testing.assert_allclose(p.pseudo_inverse(th), Jp, atol=1e-8)
    out = p.sample(th, np.random.default_rng(3))
    np.testing.assert_array_equal(out, SK.clip(info["unclipped"]))


def _planar_arm():
    """Two hinges about z (shoulder, elbow) of a fixed base: D = 2, end-effectors elbow and hand."""
    return Skeleton(joint_names=["base", "elbow", "hand"], parents=[-1, 0, 1],
                    offsets=[[0, 0, 0], [0, -0.3, 0], [0, -0.25, 0]], joint_types=["fixed", "hinge", "fixed"],
                    dof_joint=[0, 1], dof_kind=[ROTATION, ROTATION], dof_axis=[[0, 0, 1], [0, 0, 1]],
                    dof_names=["base.Rz", "elbow.Rz"], lower=[-np.inf, -np.inf], upper=[np.inf, np.inf],
                    bones=[[0, 1], [1, 2]], radii=[0.05, 0.04], end_effectors=[1, 2], name="arm")


def test_tangent_logpdf_normalised():
    sk = _planar_arm()
    p = TangentPrior(sk, np.array([1.0, 2.0, 0.5, 1.5, 1.0, 2.0]) * 1e-4, damping=0.0)
    prev = np.array([0.3, 0.8])
    C = p.covariance(prev)[0]
    sd = np.sqrt(np.diag(C))
    g = [np.linspace(prev[i] - 7 * sd[i], prev[i] + 7 * sd[i], 301) for i in range(2)]
    A, B = np.meshgrid(*g, indexing="ij")
    pts = np.stack([A.ravel(), B.ravel()], axis=1)
    dens = np.exp(p.logpdf(pts, prev[None])).reshape(A.shape)
    total = np.trapezoid(np.trapezoid(dens, g[1], axis=1), g[0])
    assert total == pytest.approx(1.0, abs=1e-4)
    ref = stats.multivariate_normal(prev, C).logpdf(pts[:50])
    np.testing.assert_allclose(p.logpdf(pts[:50], prev[None]), ref, rtol=1e-9)


def test_projected_info_and_solvers():
    p = PRI["projected"]
    th = np.repeat(POSE[None], 30, axis=0)
    out, info = p.sample(th, np.random.default_rng(4), return_info=True)
    assert info.iterations.shape == (30,) and info.objective.shape == (30,)
    assert p.last_info is info
    steep = p.with_solver("steepest", max_iter=50).sample(th, np.random.default_rng(4))
    assert np.all(SK.within_limits(steep, atol=0.0))
    with pytest.raises(ValueError, match="solver"):
        ProjectedPrior(SK, p.variances, solver="bfgs")


def test_scale_factors_shrink_the_feet():
    base = PRI["projected"]
    still = base.with_scales({"l_ankle": 0.1, "r_ankle": 0.1})
    i = SK.end_effector_names.index("l_ankle")
    np.testing.assert_allclose(still.variances[3 * i:3 * i + 3],
                               np.maximum(base.variances[3 * i:3 * i + 3] * 0.01, 1e-8))
    ang = PRI["angular"].with_scales({"l_knee": 0.5, "r_hip.Rx": 2.0})
    assert ang.variances[SK.dof_index("l_knee.Rx")] == pytest.approx(
        max(PRI["angular"].variances[SK.dof_index("l_knee.Rx")] * 0.25, 1e-8))
    with pytest.raises(ValueError, match="l_ankle"):
        base.with_scales({"l_ankle": -1})
    with pytest.raises(ValueError, match="not an end-effector"):
        base.with_scales({"nose": 0.5})
    with pytest.raises(ValueError, match="neither"):
        PRI["angular"].with_scales({"nose": 0.5})


def test_learning_from_motion_and_registry():
    for name in PRIORS:
        p = make_prior(name, motion=MOTION)
        assert p.name == name
    a = make_prior("angular", motion=MOTION)
    # the default motion's fitted angles are its own, so are the learned variances — except for
    # twists the end-effectors cannot see (the neck's under a straight head, a straight arm's)
    ref = np.maximum(np.diff(MOTION.theta, axis=0).var(axis=0), 1e-8)
    seen = [i for i, n in enumerate(SK.dof_names) if n not in ("neck.Ry", "l_shoulder.Ry", "r_shoulder.Ry")]
    np.testing.assert_allclose(a.variances[seen], ref[seen], rtol=1e-3, atol=1e-9)
    with pytest.raises(ValueError, match="prior must be"):
        make_prior("gaussian", motion=MOTION)
    with pytest.raises(ValueError, match="either motion"):
        make_prior("tangent")


def test_bad_input():
    p = PRI["angular"]
    with pytest.raises(TypeError, match="rng"):
        p.sample(POSE[None], 0)
    with pytest.raises(ValueError, match="theta_prev"):
        p.sample(POSE[None, :5], np.random.default_rng())
    bad = POSE[None].copy()
    bad[0, 3] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        PRI["projected"].sample(bad, np.random.default_rng())
    out = POSE[None].copy()
    out[0, SK.dof_index("l_elbow.Rx")] = 1.0
    with pytest.raises(ValueError, match="outside the joint limits"):
        PRI["tangent"].sample(out, np.random.default_rng())
    with pytest.raises(ValueError, match="variances"):
        AngularPrior(SK, np.zeros(SK.n_dof))
    with pytest.raises(ValueError, match="variances"):
        ProjectedPrior(SK, np.ones(5))
    with pytest.raises(ValueError, match="damping"):
        TangentPrior(SK, np.ones(3 * L), damping=-1)
    with pytest.raises(ValueError, match="positions"):
        ProjectedPrior.from_positions(SK, np.zeros((1, L, 3)))


@needs_data
def test_fig2_hand_spread_measured(data_dir):
    """Fig. 2's claim, measured: angular vs spatial hand spreads with variances from the same clip.

    The ratio is reported, not forced; on the shared clips it ranges from about 1 (waving both
    hands) to about 2.5 (punches), so the test checks only that it is measured sensibly.
    """
    from artrack.manifold.fitting import fit_angles
    from artrack.io.bvh import read_bvh

    m = read_bvh(data_dir / "bandai" / "punch_normal_001.bvh")
    fit = fit_angles(m)
    sk = fit.model
    pri = {"angular": AngularPrior.from_motion(m, sk, fit=fit), "projected": ProjectedPrior.from_motion(m, sk),
           "tangent": TangentPrior.from_motion(m, sk)}
    rng = np.random.default_rng(0)
    th = np.repeat(fit.theta[len(fit.theta) // 2][None], 400, axis=0)
    h = {k: hand_spread(sk, p.sample(th, rng)) for k, p in pri.items()}
    ratio = h["angular"] / h["projected"]
    print(f"hand spread ratio angular/projected = {ratio:.2f}, angular/tangent = "
          f"{h['angular'] / h['tangent']:.2f}")
    assert 0.3 < ratio < 30
    assert h["projected"] == pytest.approx(h["tangent"], rel=0.3)


@pytest.mark.parametrize("mu, sd, lo, hi", [
    (0.0, 1.0, -np.inf, np.inf),      # no truncation at all
    (0.99, 0.5, -1.0, 1.0),           # mean at the upper limit, wide
    (-0.999, 0.01, -1.0, 1.0),        # mean next to the lower limit, narrow
    (0.0, 10.0, -0.1, 0.3),           # nearly uniform
    (2.9, 0.05, -np.inf, 3.0),        # one-sided
])
def test_inverse_cdf_truncated_normal_matches_scipy(mu, sd, lo, hi):
    from artrack.priors.angular import truncated_normal
    rng = np.random.default_rng(5)
    x = truncated_normal(np.full(20000, mu), sd, lo, hi, rng)
    assert np.all((x >= lo) & (x <= hi))
    ref = stats.truncnorm((lo - mu) / sd, (hi - mu) / sd, loc=mu, scale=sd)
    assert stats.kstest(x, ref.cdf).pvalue > 1e-3
    assert np.mean(x) == pytest.approx(ref.mean(), abs=5 * ref.std() / np.sqrt(len(x)))


def test_tangent_kernel_equals_reference():
    p = TangentPrior(SK, np.full(3 * SK.n_end_effectors, 1e-4))
    rng = np.random.default_rng(3)
    lo = np.where(np.isfinite(SK.lower), SK.lower, -1.0)
    hi = np.where(np.isfinite(SK.upper), SK.upper, 1.0)
    th = rng.uniform(lo, hi, size=(64, SK.n_dof))
    w = rng.standard_normal((64, 3 * SK.n_end_effectors)) * 0.02
    np.testing.assert_allclose(p.displacement(th, w), p.displacement(th, w, backend="numpy"), rtol=1e-9, atol=1e-12)
