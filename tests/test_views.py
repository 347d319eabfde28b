"""Simulated single views of complete clouds: what a camera sees, seeded, and refused input."""

import numpy as np
import pytest

from toolsub.features.views import (View, ViewError, ViewSettings, directions_above,
                                    random_directions, simulate_views, spread_directions,
                                    spread_directions_above, visible_points)


def sphere(n=4000, seed=0):
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def test_a_camera_sees_the_near_cap_of_a_sphere():
    points = sphere()
    camera = np.array([0.0, 0.0, 10.0])
    seen = points[visible_points(points, camera)]
    # From distance d a unit sphere shows the cap z > 1/d: a share (1 - 1/d) / 2 of its area.
    assert abs(len(seen) / len(points) - (1 - 1 / 10) / 2) < 0.05
    assert (seen[:, 2] > 0.0).all()        # nothing of the far side (HPR keeps a thin rim)


def test_a_plate_hides_what_lies_under_it():
    rng = np.random.default_rng(1)
    top = np.column_stack([rng.uniform(-1, 1, (2000, 2)), np.full(2000, 0.5)])
    under = np.column_stack([rng.uniform(-0.3, 0.3, (300, 2)), np.zeros(300)])
    points = np.vstack([top, under])
    seen = visible_points(points, np.array([0.0, 0.0, 20.0]))
    assert (seen < len(top)).mean() > 0.99          # almost only the plate
    assert (seen >= len(top)).sum() < 0.02 * len(under)


def test_views_are_seeded_capped_and_noisy_along_the_ray():
    points = sphere(6000)
    settings = ViewSettings(views=3, points=500, depth_noise=0.0)
    first = simulate_views(points, settings, seed=4)
    again = simulate_views(points, settings, seed=4)
    other = simulate_views(points, settings, seed=5)
    assert len(first) == 3 and all(isinstance(v, View) for v in first)
    for a, b in zip(first, again):
        np.testing.assert_array_equal(a.points, b.points)
    assert not np.array_equal(first[0].camera, other[0].camera)
    assert all(len(v.points) == 500 for v in first)
    # Without noise, every view point is a point of the cloud.
    cloud = {tuple(p) for p in points.round(12)}
    assert all(tuple(p) in cloud for p in first[0].points.round(12))
    noisy = simulate_views(points, ViewSettings(views=1, points=0, depth_noise=0.01), seed=4)[0]
    plain = simulate_views(points, ViewSettings(views=1, points=0, depth_noise=0.0), seed=4)[0]
    moved = noisy.points - plain.points
    rays = plain.points - plain.camera
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    along = np.sum(moved * rays, axis=1)
    np.testing.assert_allclose(moved, along[:, None] * rays, atol=1e-12)   # on the ray only
    diagonal = np.linalg.norm(points.max(0) - points.min(0))
    assert abs(along.std() / diagonal - 0.01) < 0.002


def test_directions_are_unit_and_spread():
    d = random_directions(5000, np.random.default_rng(0))
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    assert np.abs(d.mean(axis=0)).max() < 0.05


def test_spread_directions_keep_apart_and_are_still_uniform():
    # Four independent directions often crowd (two within 45 degrees in about a third of the
    # draws); four spread ones never come within 60 degrees.
    def closest(d):
        return np.max(np.triu(d @ d.T, 1))

    spread = [closest(spread_directions(4, np.random.default_rng(s))) for s in range(200)]
    drawn = [closest(random_directions(4, np.random.default_rng(s))) for s in range(200)]
    assert max(spread) < np.cos(np.radians(60))
    assert np.mean(np.array(drawn) > np.cos(np.radians(45))) > 0.2
    pooled = np.vstack([spread_directions(4, np.random.default_rng(s)) for s in range(2000)])
    np.testing.assert_allclose(np.linalg.norm(pooled, axis=1), 1.0)
    assert np.abs(pooled.mean(axis=0)).max() < 0.03


def test_spread_views_from_above_go_round_the_object_both_ways_up():
    points = np.random.default_rng(2).normal(size=(3000, 3)) * [4.0, 2.0, 0.5]
    centred = points - points.mean(axis=0)
    axes = np.linalg.eigh(centred.T @ centred)[1]        # the table's up: the smallest axis
    rng = np.random.default_rng(3)
    for _ in range(50):
        d = spread_directions_above(points, 4, 30.0, rng)
        up = d @ axes[:, 0]
        assert sorted(np.sign(up)) == [-1, -1, 1, 1]                 # two each way up
        assert (np.degrees(np.arcsin(np.abs(up))) >= 30.0 - 1e-9).all()
        azimuth = np.sort(np.degrees(np.arctan2(d @ axes[:, 1], d @ axes[:, 2])) % 360)
        gaps = np.diff(np.concatenate([azimuth, azimuth[:1] + 360]))
        np.testing.assert_allclose(gaps, 90.0, atol=1e-6)          # a quarter turn apart
    # Elevations: one in each quarter of [30, 90] degrees.
    heights = np.degrees(np.arcsin(np.abs(spread_directions_above(points, 4, 30.0,
                                                                  rng) @ axes[:, 0])))
    assert sorted(((heights - 30) // 15).astype(int)) == [0, 1, 2, 3]
    # Independent draws are what the setting's default still gives: the default's cameras
    # lie along directions_above's draws from the same generator.
    plain = directions_above(points, 4, 30.0, np.random.default_rng(0))
    views = simulate_views(points, ViewSettings(views=4, camera="above", points=0,
                                                depth_noise=0.0), seed=0)
    centre = (points.min(axis=0) + points.max(axis=0)) / 2
    cameras = np.array([v.camera for v in views]) - centre
    np.testing.assert_allclose(cameras / np.linalg.norm(cameras, axis=1, keepdims=True), plain,
                               atol=1e-12)


def test_spread_is_saved_only_when_set():
    assert "spread" not in ViewSettings().to_meta()
    meta = ViewSettings(views=4, spread=True).to_meta()
    assert meta["spread"] is True and ViewSettings(**meta) == ViewSettings(views=4, spread=True)


@pytest.mark.parametrize("points, message", [
    (np.zeros((5, 3)), "at least 10 points"),
    (np.zeros((20, 2)), "finite (n, 3)"),
    (np.full((20, 3), np.nan), "finite (n, 3)"),
    (np.ones((20, 3)), "same point"),
])
def test_clouds_no_view_can_be_made_of_are_refused(points, message):
    with pytest.raises(ViewError, match=message.replace("(", r"\(").replace(")", r"\)")):
        simulate_views(points)


def test_flat_clouds_fail_with_a_view_error_not_a_qhull_trace():
    line = np.column_stack([np.linspace(0, 1, 50), np.zeros(50), np.zeros(50)])
    with pytest.raises(ViewError):
        visible_points(line, np.array([0.0, 0.0, 5.0]))


@pytest.mark.parametrize("kwargs", [{"views": 0}, {"points": -1}, {"depth_noise": -0.1},
                                    {"distance": 0.1}, {"radius_factor": 1.0},
                                    {"spread": "yes"}])
def test_bad_view_settings_are_refused(kwargs):
    with pytest.raises(ValueError):
        ViewSettings(**kwargs)
