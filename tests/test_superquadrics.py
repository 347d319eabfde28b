"""Superquadric fitting on synthetic shapes with known answers."""

import time
import zlib

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from toolsub.errors import CloudError
from toolsub.features.superquadrics import (FEATURE_NAMES, _signed_power, fit_superquadric,
                                            fit_tool, radial_distance)
from toolsub.models import load_scorer
from toolsub.models.superquadric import SuperquadricNeighbourVoteScorer


def sample_sq(sizes, exponents, n, rng, noise=0.01):
    """Points on an SQ surface (parametric sampling) with Gaussian noise."""
    eta = rng.uniform(-np.pi / 2, np.pi / 2, n)
    omega = rng.uniform(-np.pi, np.pi, n)
    e1, e2 = exponents
    p = np.stack([sizes[0] * _signed_power(np.cos(eta), e1) * _signed_power(np.cos(omega), e2),
                  sizes[1] * _signed_power(np.cos(eta), e1) * _signed_power(np.sin(omega), e2),
                  sizes[2] * _signed_power(np.sin(eta), e1)], axis=1)
    return p + rng.normal(scale=noise * np.mean(sizes), size=p.shape)


def posed(points, rng, scale=1.0):
    rotation = Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix()
    shift = rng.uniform(-100, 100, 3)
    return points @ rotation.T * scale + shift, rotation, shift


SHAPES = {
    "box": ((1.0, 0.6, 2.0), (0.1, 0.1)),
    "cylinder": ((0.5, 0.5, 2.0), (0.1, 1.0)),
    "ellipsoid": ((1.0, 0.7, 1.5), (1.0, 1.0)),
    "pinched": ((0.4, 0.8, 1.3), (0.5, 1.5)),
}


@pytest.mark.parametrize("name", SHAPES)
@pytest.mark.parametrize("scale", [0.01, 1.0, 5000.0])
def test_full_views_are_recovered(name, scale):
    sizes, exponents = SHAPES[name]
    rng = np.random.default_rng(zlib.crc32(name.encode()) % 1000)  # the same in every run
    points, rotation, shift = posed(sample_sq(sizes, exponents, 3000, rng), rng, scale)
    fit = fit_superquadric(points, seed=0)
    np.testing.assert_allclose(np.sort(fit.sizes) / scale, np.sort(sizes), rtol=0.05)
    assert abs(fit.sizes[2] / scale - sizes[2]) < 0.05 * sizes[2]  # z is the long axis
    np.testing.assert_allclose(fit.exponents, exponents, atol=0.15)
    np.testing.assert_allclose(fit.centre, shift, atol=0.05 * scale * max(sizes))
    assert abs(fit.rotation[:, 2] @ rotation[:, 2]) > 0.99
    assert fit.residual < 0.05


@pytest.mark.parametrize("name", ["box", "cylinder", "ellipsoid"])
def test_partial_view_from_one_side(name):
    sizes, exponents = SHAPES[name]
    rng = np.random.default_rng(3)
    points = sample_sq(sizes, exponents, 6000, rng)
    seen = points[points[:, 0] > -0.2 * sizes[0]]  # what a camera on the +x side sees
    fit = fit_superquadric(seen, seed=0)
    np.testing.assert_allclose(fit.sizes[2], sizes[2], rtol=0.10)
    np.testing.assert_allclose(np.sort(fit.sizes[:2]), np.sort(sizes[:2]), rtol=0.25)
    assert np.abs(fit.exponents - exponents).max() < 0.35


def test_fits_are_deterministic_and_fast():
    rng = np.random.default_rng(0)
    points = sample_sq(*SHAPES["cylinder"], 20000, rng)
    start = time.perf_counter()
    a = fit_superquadric(points, seed=4)
    assert time.perf_counter() - start < 10
    b = fit_superquadric(points, seed=4)
    np.testing.assert_array_equal(a.sizes, b.sizes)


def test_two_part_tool_is_split_near_the_joint():
    rng = np.random.default_rng(1)
    handle = sample_sq((0.1, 0.1, 1.0), (0.2, 1.0), 3000, rng, noise=0.005)
    head = sample_sq((0.5, 0.25, 0.3), (0.2, 0.2), 3000, rng, noise=0.005) + [0, 0, 1.3]
    points, _, _ = posed(np.vstack([handle, head]), rng, scale=20)
    tool = fit_tool(points, seed=0)
    # The joint is at z = 1.0 of a tool spanning z in [-1, 1.6]: fraction 2/2.6.
    assert abs(max(tool.split, 1 - tool.split) - 2.0 / 2.6) < 0.08
    big, small = tool.parts
    assert big.volume >= small.volume
    features = tool.features
    assert features.shape == (len(FEATURE_NAMES),) and np.isfinite(features).all()
    rescaled = fit_tool(points * 1e-3, seed=0).features
    np.testing.assert_allclose(rescaled, features, rtol=1e-3, atol=1e-6)  # scale-free


@pytest.mark.parametrize("points, problem", [
    (np.zeros((3, 3)), "at least 10 points"),
    (np.outer(np.linspace(0, 1, 50), [1, 2, 3]), "on a line"),
    (np.ones((50, 3)), "coincide"),
    (np.zeros((50, 2)), "shape"),
    (np.full((50, 3), np.nan), "NaN"),
])
def test_degenerate_clouds_give_clear_errors(points, problem):
    with pytest.raises(CloudError, match=problem):
        fit_superquadric(points)


def test_plane_gets_a_flat_fit_not_a_hang():
    rng = np.random.default_rng(0)
    plane = np.column_stack([rng.uniform(-1, 1, 500), rng.uniform(-2, 2, 500), np.zeros(500)])
    start = time.perf_counter()
    fit = fit_superquadric(plane)
    assert time.perf_counter() - start < 10
    assert fit.sizes.min() < 0.05 * fit.sizes.max()


def test_radial_distance_is_zero_on_the_surface_and_grows_off_it():
    rng = np.random.default_rng(0)
    on = sample_sq((1, 2, 3), (0.3, 0.7), 500, rng, noise=0)
    assert radial_distance(on, (1, 2, 3), (0.3, 0.7)).max() < 1e-6
    assert (radial_distance(on * 1.2, (1, 2, 3), (0.3, 0.7)) > 0.1).all()


def test_superquadric_scorer_votes_by_neighbours(tmp_path):
    rng = np.random.default_rng(0)
    X = np.vstack([rng.normal(0, 1, (30, 4)), rng.normal(4, 1, (30, 4))])
    y = np.repeat([1, 0], 30)
    scorer = SuperquadricNeighbourVoteScorer(k=5).fit(X, y)
    scores = scorer.score(np.array([[0, 0, 0, 0], [4, 4, 4, 4.0]]))
    assert scores[0] == pytest.approx(5.5 / 6) and scores[1] == pytest.approx(0.5 / 6)
    scorer.save(tmp_path / "sq.npz")
    np.testing.assert_array_equal(load_scorer(tmp_path / "sq.npz").score(X), scorer.score(X))


def test_pictures_and_the_notebook_that_shows_them(tmp_path):
    import ast
    import json
    from pathlib import Path

    from toolsub.plots import draw_tool_fit, superquadric_gallery

    rng = np.random.default_rng(0)
    handle = sample_sq((0.1, 0.1, 1.0), (0.2, 1.0), 800, rng)
    head = sample_sq((0.5, 0.25, 0.3), (0.2, 0.2), 800, rng) + [0, 0, 1.3]
    tool = np.vstack([handle, head])
    draw_tool_fit(tool, fit_tool(tool), tmp_path / "one.png", title="hammer")
    examples = {"hit": [("a", tool, fit_tool(tool)), ("b", tool * 2, fit_tool(tool * 2))]}
    superquadric_gallery(examples, tmp_path / "grid.png")
    for name in ("one.png", "grid.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    notebook = json.loads((Path(__file__).parent.parent / "notebooks" /
                           "superquadrics.ipynb").read_text())
    code = [c for c in notebook["cells"] if c["cell_type"] == "code"]
    assert any("superquadric_gallery" in "".join(c["source"]) for c in code)
    for cell in code:
        ast.parse("".join(cell["source"]))
