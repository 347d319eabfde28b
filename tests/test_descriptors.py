"""Shape descriptor blocks and their feature step (toolsub/features/descriptors.py), on
synthetic tools: widths, the manifest round trip and its refusals, seeds, invariance, density,
bad clouds, and a tool model scored and saved with the step."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from toolsub.errors import ToolsubError
from toolsub.features.cues import gravity_cue_row
from toolsub.features.descriptors import (BLOCKS, D2_BINS, UP_BLOCKS, DescriptorCloudError,
                                          DescriptorStep, check_cloud, normalise)
from toolsub.features.step_meta import step_from_meta
from toolsub.features.steps import Features
from toolsub.models.superquadric import SuperquadricNeighbourVoteScorer
from toolsub.modelset import ModelSet
from toolsub.toolmodel import Candidate, ModalityModel, ToolModel

# Cheap parts for most tests: ESF with one draw costs ~10 ms a cloud, eight ~70 ms.
FAST = DescriptorStep(parts=("esf", "d2", "fpfh", "extent"), seed=3, draws=1)
ROTATION = Rotation.from_euler("xyz", [0.4, -1.2, 2.0]).as_matrix()


def tool(rng, length=1.0, head=0.3, n=2000):
    """Points on a tool-like surface: a cylindrical handle of ``length`` along z ending in a
    box ``head`` wide and 0.12 thick (a spatula when wide, a screwdriver when narrow)."""
    handle_n = n // 2
    angle = rng.uniform(0, 2 * np.pi, handle_n)
    handle = np.stack([0.06 * np.cos(angle), 0.06 * np.sin(angle),
                       rng.uniform(0, length, handle_n)], axis=1)
    box = rng.uniform(-1, 1, (n - handle_n, 3))
    face = np.argmax(np.abs(box), axis=1)          # push each point onto its nearest face
    box[np.arange(len(box)), face] = np.sign(box[np.arange(len(box)), face])
    return np.concatenate([handle, box * [head / 2, 0.06, head / 2] + [0, 0, length + head / 2]])


@pytest.fixture(scope="module")
def cloud():
    return tool(np.random.default_rng(0))


# --- widths and kinds ---------------------------------------------------------------------------

def test_block_widths_and_step_width(cloud):
    for name, block in BLOCKS.items():
        row = block.function(cloud, 0, 1) if name == "esf" else \
            block.function(cloud, (0, 0, 1), 0) if name in UP_BLOCKS else block.function(cloud, 0)
        assert row.shape == (block.width,) and np.isfinite(row).all(), name
    assert BLOCKS["esf"].width == 640 and BLOCKS["d2"].width == D2_BINS == 32
    assert BLOCKS["fpfh"].width == 66 and BLOCKS["extent"].width == 8
    features = FAST([cloud, cloud[::2]])
    assert isinstance(features, Features) and features.kind == FAST.kind
    assert features.values.shape == (2, FAST.width()) == (2, 746)
    assert len(FAST.columns()) == FAST.width()
    assert FAST([]).values.shape == (0, 746)


def test_d2_is_a_probability_vector(cloud):
    row = BLOCKS["d2"].function(cloud, 0)
    assert (row >= 0).all() and row.sum() == pytest.approx(1.0)


def test_parts_take_the_canonical_order():
    step = DescriptorStep(parts=("extent", "d2"))
    assert step.parts == ("d2", "extent") and step.kind == "descriptors:d2+extent"
    assert step.width() == 40 and step.modality == "shape"
    assert step == DescriptorStep(parts=["d2", "extent"])


# --- the manifest -------------------------------------------------------------------------------

def test_meta_round_trip():
    for step in (FAST, DescriptorStep(parts=("fpfh",), seed=2**32 - 1, draws=64),
                 DescriptorStep(parts=("cues", "gravity"), up=(0.0, 0.19, 0.98))):
        meta = step.to_meta()
        assert DescriptorStep.from_meta(meta) == step
        assert step_from_meta(meta) == step        # through the one reader of every family


@pytest.mark.parametrize("change, words", [
    ({"parts": ["esf", "shot"]}, "unknown descriptor part 'shot'"),
    ({"parts": ["d2", "d2"]}, "repeat"),
    ({"parts": []}, "at least one part"),
    ({"parts": "d2"}, "must be a list"),
    ({"parts": [3]}, "unknown descriptor part 3"),
    ({"draws": 0}, "draws must be from 1 to 64"),
    ({"draws": 65}, "draws must be from 1 to 64"),
    ({"draws": "8"}, "draws must be a whole number"),
    ({"draws": True}, "draws must be a whole number"),
    ({"seed": 1.5}, "seed must be a whole number"),
    ({"seed": "0"}, "seed must be a whole number"),
    ({"seed": None}, "seed must be a whole number"),
    ({"seed": -1}, "seed must be in"),
    ({"kind": "descriptors:d2"}, "does not match its parts"),
    ({"parts": ["fpfh", "esf", "d2", "extent"]}, "does not match its parts"),
    ({"version": 2}, "version 2"),
    ({"extra": 1}, "unknown keys ['extra']"),
    ({"up": [0, 0]}, "up must be three finite numbers"),
    ({"up": [0, 0, 0]}, "not all 0"),
    ({"up": [0, float("nan"), 1]}, "up must be three finite numbers"),
    ({"up": "up"}, "up must be three"),
])
def test_from_meta_refuses_hostile_entries(change, words):
    meta = {**FAST.to_meta(), **change}
    with pytest.raises(ValueError) as caught:
        DescriptorStep.from_meta(meta)
    assert words in str(caught.value)


def test_from_meta_refuses_missing_keys_and_non_objects():
    meta = FAST.to_meta()
    del meta["seed"]
    with pytest.raises(ValueError, match="missing keys"):
        DescriptorStep.from_meta(meta)
    with pytest.raises(ValueError, match="object"):
        DescriptorStep.from_meta(["descriptors:d2"])


def test_the_gravity_block_is_measured_along_the_steps_up(cloud):
    """The gravity block is the gravity-aware cues along the step's up, its other blocks those
    of the step without it; a step without an up refuses to compute it, naming the block; a
    manifest of a step without gravity has no up (models saved before the block still load)."""
    up = (0.0, 0.19, 0.98)
    step = DescriptorStep(parts=("extent", "cues", "gravity"), up=up)
    row = step.row(cloud)
    np.testing.assert_array_equal(row[-len(BLOCKS["gravity"].function(cloud, up)):],
                                  gravity_cue_row(cloud, up))
    np.testing.assert_array_equal(row[:DescriptorStep(("extent", "cues")).width()],
                                  DescriptorStep(("extent", "cues")).row(cloud))
    assert step.columns()[-1] == "gravity_size_m" and len(step.columns()) == step.width()
    # Along another up the same cloud measures otherwise: the block reads the direction.
    assert not np.array_equal(DescriptorStep(("gravity",), up=(1, 0, 0)).row(cloud),
                              DescriptorStep(("gravity",), up=up).row(cloud))
    with pytest.raises(DescriptorCloudError, match="gravity block needs the rig's up"):
        DescriptorStep(("cues", "gravity")).row(cloud, "mug.ply")
    assert "up" not in FAST.to_meta()


def test_block_columns_cut_a_row_down_to_the_step_of_those_blocks(cloud):
    step = DescriptorStep(parts=("d2", "extent", "cues", "gravity"), up=(0.0, 0.0, 1.0))
    row = step.row(cloud)
    for parts in (("cues",), ("d2", "gravity"), ("extent", "cues")):
        alone = DescriptorStep(parts=parts, up=(0.0, 0.0, 1.0))
        np.testing.assert_array_equal(row[step.block_columns(parts)], alone.row(cloud))
    with pytest.raises(ValueError, match=r"blocks \['esf'\] are not in the step"):
        step.block_columns(("esf",))


# --- seeds and invariance -----------------------------------------------------------------------

def test_same_clouds_same_rows_whatever_the_jobs(cloud):
    clouds = [cloud, tool(np.random.default_rng(1), head=0.1), cloud[::3]]
    first = FAST(clouds).values
    assert np.array_equal(first, FAST(clouds).values)
    assert np.array_equal(first, FAST(clouds, n_jobs=2).values)
    other = DescriptorStep(parts=("d2",), seed=4)([cloud]).values
    assert not np.array_equal(other, DescriptorStep(parts=("d2",), seed=3)([cloud]).values)


def test_scaled_clouds_give_the_same_row(cloud):
    # As read from a PLY (float32): then x 1000 is exact in float64, and so is the row.
    cloud = cloud.astype(np.float32)
    row = FAST.row(cloud)
    for factor in (1000.0, 0.25, 2.0 ** 20):
        assert np.array_equal(FAST.row(cloud.astype(np.float64) * factor), row), factor
    # Any other factor rounds the coordinates, and the row by as little.
    np.testing.assert_allclose(FAST.row(cloud * 1e-3), row, atol=2e-3)


def test_moved_clouds_give_the_same_row(cloud):
    moved = FAST.row(cloud + [250.0, -40.0, 7.0])
    np.testing.assert_allclose(moved, FAST.row(cloud), atol=2e-3)


def test_rotation_invariant_blocks(cloud):
    turned = cloud @ ROTATION.T
    for part in ("d2", "extent"):
        np.testing.assert_allclose(BLOCKS[part].function(turned, 0),
                                   BLOCKS[part].function(cloud, 0), atol=1e-9, err_msg=part)
    # FPFH is invariant but for the voxel grid of its down-sampling, which does not turn.
    a, b = BLOCKS["fpfh"].function(cloud, 0), BLOCKS["fpfh"].function(turned, 0)
    assert np.abs(a - b).max() < 0.1


def test_normalise_centres_and_scales(cloud):
    unit = normalise(cloud * 17000 + 5)
    np.testing.assert_allclose(unit.mean(axis=0), 0, atol=1e-12)
    assert np.sqrt((unit ** 2).sum(axis=1).mean()) == pytest.approx(1.0)


def test_fpfh_depends_little_on_density(cloud):
    fpfh = BLOCKS["fpfh"].function
    half = cloud[np.random.default_rng(5).permutation(len(cloud))[: len(cloud) // 2]]
    full, thinned = fpfh(cloud, 0), fpfh(half, 0)
    other = fpfh(tool(np.random.default_rng(6), length=0.3, head=0.6), 0)
    assert np.abs(full - thinned).max() < 0.05
    # A random half stays much nearer its cloud than another shape is.
    assert np.linalg.norm(full - thinned) < 0.5 * np.linalg.norm(full - other)


# --- bad clouds ----------------------------------------------------------------------------------

@pytest.mark.parametrize("points, words", [
    (np.random.default_rng(0).normal(size=(9, 3)), "9 distinct points"),
    (np.ones((50, 3)), "all 50 points coincide"),
    (np.r_[np.random.default_rng(0).normal(size=(20, 3)), [[np.nan, 0, 0]]], "NaN"),
    (np.outer(np.linspace(0, 1, 30), [1.0, 2.0, 3.0]), "on a line"),
    (np.zeros((20, 2)), "(n, 3)"),
    (np.array([["a", "b", "c"]] * 20), "real numbers"),
    (np.r_[np.ones((100, 3)), np.eye(3) * 2], "4 distinct points"),
])
def test_bad_clouds_are_refused_by_name(points, words):
    with pytest.raises(DescriptorCloudError) as caught:
        DescriptorStep(parts=("d2",))([np.random.default_rng(1).normal(size=(30, 3)), points],
             names=["good.ply", "bad.ply"])
    assert isinstance(caught.value, ToolsubError)
    assert str(caught.value).startswith("bad.ply: ") and words in str(caught.value)
    with pytest.raises(DescriptorCloudError):
        check_cloud(points)


# --- a tool model with the step -------------------------------------------------------------------

def test_tool_model_scores_and_survives_a_model_set(tmp_path):
    rng = np.random.default_rng(7)
    # Suitable: wide flat heads (scoop-like); unsuitable: narrow ones, at random scales.
    clouds = [tool(rng, head=h, n=1200) * rng.uniform(0.1, 1000)
              for h in (0.5, 0.6, 0.7, 0.55, 0.65, 0.08, 0.1, 0.12, 0.09, 0.11)]
    labels = np.array([1] * 5 + [0] * 5)
    step = DescriptorStep(parts=("d2", "fpfh", "extent"), seed=1)
    scorer = SuperquadricNeighbourVoteScorer(k=3, feature_kind=step.kind).fit(step(clouds), labels)
    model = ToolModel("scoop", shape=ModalityModel(scorer, step, {"rows": len(clouds)}))
    candidates = [Candidate("wide", points=tool(rng, head=0.6, n=900) * 3.0),
                  Candidate("narrow", points=tool(rng, head=0.1, n=900) * 0.01)]
    scores = model.score(candidates)
    assert scores.shape[0] > scores.shape[1]
    assert scores.basis == ["shape only", "shape only"]

    ModelSet([model], name="descriptor-test").save(tmp_path / "set")
    loaded = ModelSet.load(tmp_path / "set")["scoop"]
    assert loaded.shape.step == step
    np.testing.assert_array_equal(loaded.score(candidates).shape, scores.shape)
    with pytest.raises(ToolsubError, match="give the cloud"):
        loaded.score([Candidate("given", esf=np.zeros(640))])
