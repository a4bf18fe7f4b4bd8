"""Several people in the clouds: every person found, one chosen by a rule, that one's points only after."""

import numpy as np
import pytest

from artrack.errors import ArgumentError
from artrack.initialisation.people import (PersonGate, choose_person, from_left, parse_person, people_in_start)
from artrack.initialisation.person import PersonNotFoundError, find_people, find_person, up_rotation

from ..conftest import needs_data


def _figure(rng, x, z, scale=1.0, n=1500):
    """A fused cloud (m) of a standing figure on the floor y = 0 at (x, z): legs, torso, arms, head."""
    parts = [((-0.1, 0.45, 0.0), (0.07, 0.45, 0.07)), ((0.1, 0.45, 0.0), (0.07, 0.45, 0.07)),
             ((0.0, 1.2, 0.0), (0.18, 0.3, 0.12)),
             ((-0.3, 1.2, 0.0), (0.05, 0.28, 0.05)), ((0.3, 1.2, 0.0), (0.05, 0.28, 0.05)),
             ((0.0, 1.65, 0.0), (0.09, 0.11, 0.09))]
    w = np.array([r[1] * (r[0] + r[2]) for _, r in parts])
    out = []
    for (c, r), m in zip(parts, rng.multinomial(n, w / w.sum())):
        a, h = rng.uniform(0, 2 * np.pi, m), rng.uniform(-1, 1, m)
        out.append(np.stack([c[0] + r[0] * np.cos(a), c[1] + r[1] * h, c[2] + r[2] * np.sin(a)], axis=1))
    P = np.concatenate(out) * scale
    return P + np.array([x, 0.0, z]) + rng.normal(0, 0.003, P.shape)


def _three(rng):
    """Three figures from left (-x) to right (+x): middle-sized, the largest (nearest the origin), smallest."""
    return [_figure(rng, -2.0, 0.0, 1.0, 1200), _figure(rng, 0.0, 0.5, 1.15, 1500),
            _figure(rng, 2.0, 0.0, 0.9, 1000)]


def test_every_person_is_found_largest_first_with_centroid_height_and_size():
    rng = np.random.default_rng(0)
    figures = _three(rng)
    people, judged = find_people(np.concatenate(figures), 0.0)
    assert len(people) == 3 and sum(j["person"] for j in judged) == 3
    assert [round(float(p.centroid[0])) for p in people] == [0, -2, 2]  # largest first: middle, left, right
    assert people[0].count > people[1].count > people[2].count
    for p, f in zip(people, [figures[1], figures[0], figures[2]]):
        np.testing.assert_allclose(p.centroid, f.mean(axis=0), atol=0.02)
        assert p.height_m == pytest.approx(float(np.percentile(f[:, 1], 99.5)), abs=0.03)
        assert len(p.points) == np.sum(f[:, 1] > 0.02)  # every point of the figure above the floor, no other's
    # find_person is the largest of them, as it always was
    np.testing.assert_array_equal(find_person(np.concatenate(figures), 0.0)[0], people[0].points)


def test_the_rules_choose_largest_nearest_and_by_index_from_the_left():
    people, _ = find_people(np.concatenate(_three(np.random.default_rng(1))), 0.0)
    xs = [float(p.centroid[0]) for p in people]
    assert [round(xs[i]) for i in from_left(people)] == [-2, 0, 2]  # no camera: along +x
    assert round(xs[choose_person(people)]) == 0                     # the default is the largest
    assert round(xs[choose_person(people, "largest")]) == 0
    assert round(xs[choose_person(people, "nearest")]) == 0          # the origin, with no camera
    assert round(xs[choose_person(people, "nearest", camera_centre=(3.0, 1.0, 0.0))]) == 2
    for i, x in enumerate([-2, 0, 2]):
        assert round(xs[choose_person(people, i)]) == x
        assert round(xs[choose_person(people, f"left-{i}")]) == x
    # a camera at +z looking towards -z has +x on its right: the same order; one at -z sees it mirrored
    assert [round(xs[i]) for i in from_left(people, camera_centre=(0.0, 1.2, 4.0))] == [-2, 0, 2]
    assert [round(xs[i]) for i in from_left(people, camera_centre=(0.0, 1.2, -4.0))] == [2, 0, -2]


def test_left_is_increasing_x_of_a_cameras_own_frame():
    """Clouds in a camera's frame (x right, y down, z forward), turned to the canonical frame (+Y up)."""
    rng = np.random.default_rng(2)
    world = [_figure(rng, x, 0.0, 1.0, 1000) for x in (0.8, -0.9)]  # given right one first
    camera_frame = [np.stack([f[:, 0], 1.5 - f[:, 1], 3.0 + f[:, 2]], axis=1) for f in world]  # camera 1.5 m up
    R = up_rotation([0.0, -1.0, 0.0])
    canon = np.concatenate(camera_frame) @ R.T
    people, _ = find_people(canon, None)
    order = from_left(people, camera_centre=np.zeros(3))
    camera_x = [float((R.T @ people[i].centroid)[0]) for i in order]
    assert camera_x[0] < 0 < camera_x[1]


def test_an_index_beyond_the_people_is_a_clear_error_naming_person():
    people, _ = find_people(np.concatenate(_three(np.random.default_rng(3))[:2]), 0.0)
    with pytest.raises(ArgumentError, match=r"--person 3: person 3 asked for; the clouds hold 2 people"):
        choose_person(people, 3)
    with pytest.raises(ArgumentError, match="--person"):
        choose_person(people[:1], "left-1")


@pytest.mark.parametrize("value, parsed", [("largest", "largest"), ("Nearest", "nearest"), ("0", 0), (2, 2),
                                           ("left-1", 1), (np.int64(4), 4)])
def test_person_values_parse(value, parsed):
    assert parse_person(value) == parsed


@pytest.mark.parametrize("value", ["tallest", "-1", -1, "left-", "1.5", True, ""])
def test_bad_person_values_are_refused_naming_the_option(value):
    with pytest.raises(ArgumentError, match="--person"):
        parse_person(value)


def test_the_start_follows_the_chosen_person_through_its_frames_and_reports_everyone():
    rng = np.random.default_rng(4)
    frames = []
    for t in range(3):  # the left one walks right, the right one grows (bigger than the left one from frame 1)
        frames.append(np.concatenate([_figure(rng, -1.0 + 0.05 * t, 0.0, 1.0, 1200),
                                      _figure(rng, 1.0, 0.0, 0.95 + 0.1 * t, 1000 + 400 * t)]))
    chosen, info = people_in_start(frames, 0.0, "two.npz", person=0)
    assert [round(float(C[:, 0].mean()), 1) for C in chosen] == [-1.0, -0.9, -0.9]  # the left one throughout
    report = info["people"]
    assert report["count"] == 2 and report["tracked"] == 0 and report["rule"] == "index"
    assert [round(p["centroid_m"][0]) for p in report["people"]] == [-1, 1]
    assert [p["index"] for p in report["people"]] == [0, 1]
    largest, info = people_in_start(frames, 0.0, "two.npz")
    assert info["people"]["tracked"] == 0 and info["people"]["rule"] == "largest"  # the largest at frame 0
    assert round(float(largest[2][:, 0].mean()), 1) == -0.9
    # the report's centroids are in the input frame
    R = up_rotation([0.0, 0.0, 1.0])
    _, zinfo = people_in_start([frames[0]], 0.0, "two.npz", rotation=R)
    np.testing.assert_allclose(zinfo["people"]["people"][0]["centroid_m"],
                               R.T @ np.asarray(report["people"][0]["centroid_m"]), atol=1e-3)
    with pytest.raises(PersonNotFoundError, match=r"two.npz \(frame 1\)"):
        people_in_start([frames[0], np.zeros((10, 3))], 0.0, "two.npz")


def test_a_lone_person_passes_the_gate_untouched():
    rng = np.random.default_rng(5)
    gate = PersonGate(np.eye(3), 0.0, [[0.0, 1.0, 0.0]], 0)
    for t in range(4):
        cloud = _figure(rng, 0.05 * t, 0.0, 1.0, 1200)
        assert gate(cloud) is cloud
    assert gate.gated == 0 and gate.joined == 0
    assert abs(gate.centre[0] - 0.15) < 0.03


def test_the_gate_keeps_the_tracked_persons_points_and_drops_the_others():
    rng = np.random.default_rng(6)
    gate = PersonGate(np.eye(3), 0.0, [[-1.0, 1.0, 0.0], [1.0, 1.0, 0.0]], 1)
    for t in range(5):  # they walk towards each other, to 0.7 m apart
        a, b = _figure(rng, -1.0 + 0.13 * t, 0.0, 1.0, 900), _figure(rng, 1.0 - 0.13 * t, 0.0, 1.0, 900)
        floor = np.stack([rng.uniform(-2, 2, 200), np.zeros(200), rng.uniform(-2, 2, 200)], axis=1)
        cloud = np.concatenate([a, b, floor])
        mine = np.r_[np.zeros(len(a), bool), np.ones(len(b), bool), np.zeros(len(floor), bool)]
        # the floor's points (within 2 cm of it) are left to the tracker, which drops them
        np.testing.assert_array_equal(gate(cloud), cloud[mine | (cloud[:, 1] <= 0.02)])
    assert gate.gated == 5 and gate.joined == 0


def test_someone_walking_in_later_is_not_counted():
    rng = np.random.default_rng(7)
    gate = PersonGate(np.eye(3), 0.0, [[0.0, 1.0, 0.0]], 0)
    alone = _figure(rng, 0.0, 0.0, 1.0, 1000)
    assert gate(alone) is alone
    for x in (2.0, 1.6, 1.2):
        me, other = _figure(rng, 0.0, 0.0, 1.0, 1000), _figure(rng, x, 0.3, 1.0, 1000)
        np.testing.assert_array_equal(gate(np.concatenate([me, other])),
                                      np.concatenate([me, other[other[:, 1] <= 0.02]]))
    assert gate.joined == 1 and gate.gated == 3
    me = _figure(rng, 0.0, 0.0, 1.0, 1000)
    assert gate(me) is me and len(gate.centres) == 1  # gone again: forgotten


def _two_strangers(data_dir, frames=6):
    from artrack.experiments.strangers import simulate_stranger

    bvh = data_dir / "bandai" / "bye_normal_001.bvh"
    left = simulate_stranger(bvh, scale=1.0, turn_deg=180.0, shift=(-1.0, 0.0, 0.0), frames=frames, cameras=4)
    right = simulate_stranger(bvh, scale=1.1, turn_deg=180.0, shift=(1.0, 0.0, 0.0), frames=frames, cameras=4,
                              sensor_seed=1)
    return left, right, [np.concatenate([a, b]) for a, b in zip(left["clouds"], right["clouds"])]


@needs_data
def test_two_simulated_strangers_are_two_people_in_order_from_the_left(data_dir):
    from artrack.initialisation.person import voxel_downsample

    left, right, clouds = _two_strangers(data_dir, frames=2)
    people, _ = find_people(voxel_downsample(clouds[0], 1500), None)
    assert len(people) == 2
    order = from_left(people)
    for i, s in zip(order, (left, right)):
        np.testing.assert_allclose(people[i].centroid[[0, 2]], s["truth"][0].mean(axis=0)[[0, 2]], atol=0.25)
    assert choose_person(people, "largest") == order[1]  # the taller one, on the right
