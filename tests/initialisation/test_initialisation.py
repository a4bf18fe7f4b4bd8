"""The start from the clouds alone: the scaled model, the up axis, and bad input."""

import numpy as np
import pytest

from artrack.core.humans import default_human
from artrack.errors import PointCloudError
from artrack.initialisation.start import initialise, scaled_human, stature
from artrack.initialisation.person import PersonNotFoundError, up_rotation
from artrack.simulation.sensor import StereoCamera, simulate_points

CHEAP = dict(n_particles=120, layers=5, refine=False, frames=1, search_points=300)


def _cloud(seed=0, scale=1.0):
    sk = scaled_human(1.75 * scale)
    th = sk.zero_pose()
    th[sk.dof_index("pelvis.Ty")] = 0.95 * scale
    th[sk.dof_index("l_shoulder.Rz")] = 0.4
    th[sk.dof_index("r_shoulder.Rz")] = -0.4
    cams = [StereoCamera.from_look_at((3 * np.sin(a), 1.4, 3 * np.cos(a)), (0.0, 1.0 * scale, 0.0))
            for a in (0.0, 2.1, 4.2)]
    rng = np.random.default_rng(seed)
    return np.concatenate([simulate_points(sk, th, c, rng, 600) for c in cams]), sk


@pytest.mark.parametrize("h", [1.0, 1.4, 1.75, 2.0])
def test_scaled_human_has_the_height_asked_for(h):
    m = scaled_human(h)
    assert stature(m) == pytest.approx(h, rel=1e-9)
    assert m.dof_names == default_human().dof_names
    np.testing.assert_allclose(m.radii, default_human().radii * h / 1.75)
    longer = scaled_human(h, arms=1.1, legs=0.9)
    assert stature(longer) < stature(m)  # shorter legs: a shorter person
    assert longer.bone_lengths[longer.index("l_elbow")] == pytest.approx(1.1 * m.bone_lengths[m.index("l_elbow")])


def test_initialise_finds_z_up_data_and_the_same_body():
    cloud, sk = _cloud()
    y = initialise([cloud], rng=np.random.default_rng(0), **CHEAP)
    zup = cloud @ up_rotation([0.0, 0.0, 1.0])  # the same scene with +Z up
    z = initialise([zup], rng=np.random.default_rng(0), **CHEAP)
    assert y.up_axis == "y" and z.up_axis == "z"
    assert y.up_source == z.up_source == "principal-axis"  # the floor is cropped
    assert z.height == pytest.approx(y.height, rel=0.03)
    # the measured height alone (refine=False): the simulated body has no feet and a head sphere, so its
    # cloud is ~5-10 % shorter than the model's stature; the refinement over frames makes up for it
    assert 0.85 < y.height / 1.75 < 1.02
    np.testing.assert_allclose(z.rotation @ [0.0, 0.0, 1.0], [0.0, 1.0, 0.0], atol=1e-12)
    given = initialise([zup], rng=np.random.default_rng(0), up="z", **CHEAP)
    assert given.up_source == "given" and given.up_axis == "z"


def test_bad_input_names_the_source_and_frame():
    cloud, _ = _cloud()
    with pytest.raises(PointCloudError, match=r"clip.npz \(frame 0\): the frame is empty"):
        initialise([np.zeros((0, 3)), cloud], rng=np.random.default_rng(0), source="clip.npz", **CHEAP)
    bad = cloud.copy()
    bad[7, 2] = np.nan
    with pytest.raises(PointCloudError, match=r"clip.npz \(frame 1\): 1 point\(s\) are NaN"):
        initialise([cloud, bad], rng=np.random.default_rng(0), source="clip.npz",
                   **{**CHEAP, "frames": 2})
    with pytest.raises(PointCloudError, match="too few to show a person"):
        initialise([cloud[:20]], rng=np.random.default_rng(0), source="clip.npz", **CHEAP)
    tiny = cloud[cloud[:, 1] < 0.5]  # only the shins: too small to be a person
    with pytest.raises(PersonNotFoundError, match=r"clip.npz \(frame 0\): no cluster of a person's size"):
        initialise([tiny], rng=np.random.default_rng(0), source="clip.npz", **CHEAP)


def test_half_skin_needs_the_camera_centre():
    cloud, _ = _cloud()
    from artrack.errors import ArgumentError

    with pytest.raises(ArgumentError, match="camera centre"):
        initialise([cloud], rng=np.random.default_rng(0), skin="half", **CHEAP)


@pytest.mark.parametrize("psi_deg", [0.0, 40.0, 135.0, -100.0])
def test_torso_heading_is_the_normal_of_the_hips_line(psi_deg):
    from artrack.search.annealing import torso_heading

    rng = np.random.default_rng(0)
    psi = np.deg2rad(psi_deg)
    # a body 1.7 m tall whose hips are 0.36 m wide and 0.2 m deep, facing (sin psi, 0, cos psi)
    u = rng.uniform(0, 2 * np.pi, 2000)
    lat, fwd = 0.18 * np.cos(u), 0.10 * np.sin(u)
    left = np.array([np.cos(psi), -np.sin(psi)])  # (x, z) of the lateral axis
    front = np.array([np.sin(psi), np.cos(psi)])
    xz = lat[:, None] * left + fwd[:, None] * front
    pts = np.stack([xz[:, 0], rng.uniform(0.0, 1.7, 2000), xz[:, 1]], axis=1)
    got = torso_heading(pts, 0.0, 1.7, psi + 0.3)
    assert abs(np.angle(np.exp(1j * (got - psi)))) < np.deg2rad(3)
    flipped = torso_heading(pts, 0.0, 1.7, psi + np.pi - 0.3)
    assert abs(np.angle(np.exp(1j * (flipped - psi - np.pi)))) < np.deg2rad(3)
    round_body = np.stack([0.15 * np.cos(u), pts[:, 1], 0.15 * np.sin(u)], axis=1)
    assert torso_heading(round_body, 0.0, 1.7, 0.0) is None  # no clear axis
