"""Parts (toolsub.features.parts): the split into a grasp part and an action part, and the
row's numbers, on small synthetic tools whose parts are known; the block as a feature step."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from toolsub.features.descriptors import DescriptorCloudError, DescriptorStep
from toolsub.features.parts import PART_MIN_POINTS, PART_NAMES, part_row, split_parts


def slab(x, y, z, n, seed):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(*x, n), rng.uniform(*y, n), rng.uniform(*z, n)])


def hammer(n=3000):
    """A long thin handle along x and a head across it (along y) at one end."""
    return np.vstack([slab((-4, 0), (-0.15, 0.15), (-0.15, 0.15), n // 2, 1),
                      slab((0, 0.8), (-1.6, 1.6), (-0.4, 0.4), n // 2, 2)])


def spatula(n=3000):
    """A thin handle and a wide, flat blade in line with it."""
    return np.vstack([slab((-4, 0), (-0.12, 0.12), (-0.1, 0.1), n // 2, 3),
                      slab((0, 2.5), (-1.0, 1.0), (-0.03, 0.03), n // 2, 4)])


def stick(n=3000):
    return slab((-5, 5), (-0.2, 0.2), (-0.2, 0.2), n, 5)


def row(points):
    return dict(zip(PART_NAMES, part_row(points)))


def test_a_head_on_a_handle_is_the_action_part_and_the_handle_the_grasp():
    parts = row(hammer())
    # The head's second extent is 0.8 against the handle's 0.3; its first (3.2) lies across.
    assert 0.3 < parts["width_ratio"] < 0.45
    assert parts["grasp_length"] > 0.75 and 0.6 < parts["action_length"] < 0.7
    assert 0.75 < parts["split"] < 0.9                 # the cut lies near the head's end
    assert parts["axis_alignment"] < 0.3               # the head lies across the handle
    assert parts["action_fill"] > 0.5                  # a solid block


def test_a_flat_blade_is_thin_and_in_line_with_its_handle():
    parts = row(spatula())
    assert parts["action_thickness"] < 0.1             # a blade: its thickness over its width
    assert parts["axis_alignment"] > 0.9 and parts["width_ratio"] < 0.3
    assert parts["action_width"] > 0.25 > parts["grasp_width"]


def test_a_blade_thinner_than_its_handle_is_still_the_action_part():
    """The wider part acts, not the one of the larger cross-section: a blade 2.0 wide and
    0.004 thick against a handle 0.3 x 0.24."""
    blade = np.vstack([slab((-4, 0), (-0.15, 0.15), (-0.12, 0.12), 1500, 6),
                       slab((0, 2.5), (-1.0, 1.0), (-0.002, 0.002), 1500, 7)])
    parts = row(blade)
    assert parts["action_thickness"] < 0.01 and parts["grasp_thickness"] > 0.5
    assert parts["width_ratio"] < 0.2


def ladle(n=3000):
    """A handle along x and a bowl hanging below its end (off the handle's axis)."""
    v = np.random.default_rng(8).normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    bowl = v[v[:, 2] < 0][: n // 2] * [1.0, 1.0, 0.8] + [1.0, 0.0, -0.8]
    return np.vstack([slab((-4, 0), (-0.1, 0.1), (-0.08, 0.08), n // 2, 9), bowl])


def test_a_bowl_below_its_handle_is_offset_from_the_handle_s_axis():
    assert row(ladle())["offset"] > 0.1 > row(spatula())["offset"]


def test_a_uniform_stick_has_parts_of_one_width():
    assert row(stick())["width_ratio"] > 0.7
    assert row(stick())["axis_alignment"] > 0.9


def test_the_row_is_free_of_scale_position_and_rotation():
    cloud = hammer()
    turned = cloud @ Rotation.from_euler("xyz", [20, 70, -35], degrees=True).as_matrix().T
    np.testing.assert_allclose(part_row(cloud * 250.0 + [3.0, -7.0, 1.0]), part_row(cloud),
                               atol=1e-9)
    np.testing.assert_allclose(part_row(turned), part_row(cloud), atol=1e-6)


def test_the_split_keeps_every_point_once():
    from toolsub.features.cues import principal_frame

    frame = principal_frame(hammer())
    low, high, cut = split_parts(frame)
    assert len(low) + len(high) == len(frame) and 0 < cut < 1


def test_a_stray_point_cut_off_leaves_the_cloud_one_part():
    """A split that leaves a side of fewer than PART_MIN_POINTS points (one stray point far
    along the axis) describes the cloud as one part, not a one-point head."""
    cloud = np.vstack([stick(), [[200.0, 0.0, 0.0]]])
    from toolsub.features.cues import principal_frame

    low, high, _ = split_parts(principal_frame(cloud))
    assert min(len(low), len(high)) < PART_MIN_POINTS
    parts = row(cloud)
    assert parts["width_ratio"] == 1.0 and parts["axis_alignment"] > 0.999
    assert parts["offset"] == 0.0 and parts["split"] == 0.0
    assert np.isfinite(part_row(cloud)).all()


def test_large_clouds_are_subsampled_by_the_seed():
    cloud = np.vstack([hammer(3000), hammer(3000) + 1e-3])
    assert np.array_equal(part_row(cloud, seed=4), part_row(cloud, seed=4))
    assert not np.array_equal(part_row(cloud, seed=4), part_row(cloud, seed=5))


def test_the_parts_are_a_descriptor_block_with_named_columns():
    step = DescriptorStep(parts=("parts", "cues"))
    assert step.parts == ("cues", "parts") and step.kind == "descriptors:cues+parts"
    assert step.columns()[-len(PART_NAMES):] == [f"parts_{n}" for n in PART_NAMES]
    features = step([hammer(), stick()], names=["hammer", "stick"])
    assert features.values.shape == (2, step.width())
    assert DescriptorStep.from_meta(step.to_meta()) == step


def test_a_cloud_without_parts_is_refused_with_its_name():
    with pytest.raises(DescriptorCloudError, match="bar.ply"):
        DescriptorStep(parts=("parts",))([np.full((50, 3), np.nan)], names=["bar.ply"])
