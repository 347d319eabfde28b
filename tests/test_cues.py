"""Functional cues (toolsub.features.cues): each cue tells apart the shapes whose function it
describes, made here as small synthetic clouds, and the step behaves as every feature step."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from toolsub.features.cues import CUE_MAX_POINTS, CUE_NAMES, cue_row
from toolsub.features.descriptors import DescriptorCloudError, DescriptorStep


def _rng(seed):
    return np.random.default_rng(seed)


def bowl(n=3000):
    """An open hemispherical shell, opening up."""
    v = _rng(0).normal(size=(3 * n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return v[v[:, 2] < 0][:n] * [1.0, 1.0, 0.6]


def plate(n=3000):
    r, t = np.sqrt(_rng(1).uniform(0, 1, n)), _rng(2).uniform(0, 2 * np.pi, n)
    return np.column_stack([r * np.cos(t), r * np.sin(t), _rng(3).normal(0, 0.005, n)])


def box(n=3000):
    p = _rng(4).uniform(-1, 1, (n, 3))
    face = _rng(5).integers(0, 3, n)
    p[np.arange(n), face] = np.sign(p[np.arange(n), face])
    return p * [1.0, 0.7, 0.5]


def ball(n=3000):
    v = _rng(6).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def stick(n=3000):
    t = _rng(7).uniform(0, 2 * np.pi, n)
    return np.column_stack([_rng(8).uniform(-5, 5, n), 0.1 * np.cos(t), 0.1 * np.sin(t)])


def slab(x, y, z, n, seed):
    rng = _rng(seed)
    return np.column_stack([rng.uniform(*x, n), rng.uniform(*y, n), rng.uniform(*z, n)])


def fork(n=3000, prongs=(-0.6, -0.2, 0.2, 0.6)):
    """A handle, a cross bar and parallel prongs."""
    thin = (-0.05, 0.05)
    parts = [slab((-4, 0), (-0.15, 0.15), thin, n // 2, 10),
             slab((-0.2, 0), (-0.66, 0.66), thin, n // 8, 11)]
    parts += [slab((0, 1.5), (y - 0.06, y + 0.06), thin, n // 8, 12 + k)
              for k, y in enumerate(prongs)]
    return np.vstack(parts)


def paddle(n=3000):
    """A fork's handle with a solid blade where its prongs would be."""
    thin = (-0.05, 0.05)
    return np.vstack([slab((-4, 0), (-0.15, 0.15), thin, n // 2, 20),
                      slab((-0.2, 1.5), (-0.66, 0.66), thin, n // 2, 21)])


def blade(n=3000, edge=True):
    """A flat bar, thinning from its spine to an edge (or of one thickness)."""
    rng = _rng(30)
    x, y = rng.uniform(-3, 3, n), rng.uniform(-0.5, 0.5, n)
    thickness = 0.12 * (0.5 - y) + 0.005 if edge else np.full(n, 0.06)
    return np.column_stack([x, y, rng.uniform(-0.5, 0.5, n) * thickness])


def cues(points, seed=0):
    return dict(zip(CUE_NAMES, cue_row(points, seed)))


def test_a_bowl_holds_either_way_up_and_nothing_else_does():
    assert cues(bowl())["containment"] > 0.1
    assert cues(-bowl())["containment"] > 0.1                      # upside down
    assert cues(bowl())["cavity_depth"] > 0.15
    for shape in (plate, box, ball, stick, fork, blade):
        assert cues(shape())["containment"] < 0.04, shape.__name__


def test_flat_thin_long_and_compact():
    flat = cues(plate())
    assert flat["flat_share"] > 0.95 and flat["thinness"] > 0.9 and flat["elongation"] < 0.1
    round_ = cues(ball())
    assert round_["flat_share"] < 0.2 and round_["thinness"] < 0.1
    assert cues(stick())["elongation"] > 0.9
    assert cues(box())["hull_fill"] > 0.9 > cues(fork())["hull_fill"]
    assert cues(fork())["head_ratio"] > 0.5 > cues(stick())["head_ratio"]


def test_tines_are_counted_and_a_solid_blade_has_none():
    assert cues(fork())["tines"] == 4 and cues(fork())["tine_gaps"] > 0.2
    assert cues(fork(prongs=(-0.5, 0.0, 0.5)))["tines"] == 3
    assert cues(paddle())["tines"] == 1 and cues(paddle())["tine_gaps"] == 0


def test_an_edge_is_a_side_thinner_than_the_middle():
    assert cues(blade(edge=True))["edge_thinness"] > 0.5
    assert cues(blade(edge=False))["edge_thinness"] < 0.2
    flat = plate()
    flat[:, 2] = 0.0                                  # no thickness at all: no edge either
    assert cues(flat)["edge_thinness"] == 0.0


def test_a_turned_moved_and_scaled_cloud_gives_the_same_cues():
    for shape in (bowl, fork, blade):
        points = shape()
        turned = Rotation.from_euler("xyz", [20, -35, 70], degrees=True).apply(points)
        moved = turned * 7.5 + [3.0, -1.0, 40.0]
        np.testing.assert_allclose(cue_row(moved), cue_row(points), atol=0.03)


def test_the_cues_are_a_descriptor_block_seeded_and_saved():
    step = DescriptorStep(parts=("cues",), seed=3)
    clouds = [bowl(), fork(), stick(CUE_MAX_POINTS * 3)]
    features = step(clouds, names=["b", "f", "s"])
    assert features.kind == "descriptors:cues" and features.values.shape == (3, len(CUE_NAMES))
    np.testing.assert_array_equal(features.values, step(clouds).values)
    assert step.columns()[0] == "cues_containment" and len(step.columns()) == step.width()
    assert DescriptorStep.from_meta(step.to_meta()) == step
    both = DescriptorStep(parts=("cues", "extent"))
    assert both.parts == ("extent", "cues") and both.width() == 8 + len(CUE_NAMES)


@pytest.mark.parametrize("points, message", [
    (np.zeros((5, 3)), "coincide"),
    (np.full((50, 3), np.nan), "NaN"),
    (np.column_stack([np.linspace(0, 1, 50), np.zeros(50), np.zeros(50)]), "line"),
])
def test_clouds_without_cues_are_refused_by_name(points, message):
    with pytest.raises(DescriptorCloudError, match=f"pan.ply: .*{message}"):
        DescriptorStep(parts=("cues",))([points], names=["pan.ply"])


def gravity(points, up):
    from toolsub.features.cues import GRAVITY_CUE_NAMES, gravity_cue_row

    return dict(zip(GRAVITY_CUE_NAMES, gravity_cue_row(points, up)))


def test_gravity_cues_hold_water_only_the_right_way_up_and_measure_metres():
    # bowl() opens along +z: a 2 m wide, 0.6 m deep shell (units taken as metres here).
    opening_up = gravity(bowl(), (0, 0, 1))
    upside_down = gravity(bowl(), (0, 0, -1))
    assert opening_up["held_along_up"] > 0.1 and upside_down["held_along_up"] < 0.01
    assert opening_up["depth_along_up_m"] == pytest.approx(0.6, rel=0.15)
    assert opening_up["length_m"] == pytest.approx(2.0, rel=0.1)
    assert opening_up["height_m"] == pytest.approx(0.6, rel=0.1)
    # Scaled to a 20 cm bowl and tilted with its up: metres scale, the share does not.
    turn = Rotation.from_euler("xyz", [20, -10, 35], degrees=True)
    small = gravity(turn.apply(bowl() * 0.1), turn.apply([0, 0, 1]))
    assert small["size_m"] == pytest.approx(0.1 * opening_up["size_m"], rel=0.02)
    assert small["held_along_up"] == pytest.approx(opening_up["held_along_up"], abs=0.03)
    # The scale-free cue takes either way up; the gravity-aware one knows which.
    assert cues(bowl())["containment"] > 0.1
