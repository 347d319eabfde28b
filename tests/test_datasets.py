"""Checks of the released data under data/ against facts established about them
(docs/authors-data.md)."""

import collections

import numpy as np
import pytest

from toolsub import datasets, fetch, published
from toolsub.features.steps import Features
from toolsub.actions import ACTIONS
from toolsub.errors import MissingDataError, UnknownActionError
from toolsub.io.ply import read_points

pytestmark = pytest.mark.data


def test_thirty_test_objects_with_the_same_rows_in_all_six_test_files():
    reference = datasets.shape_test_objects()
    assert len(reference) == 30
    for action in ACTIONS:
        test = datasets.shape_test(action)
        assert test.objects == reference.objects
        np.testing.assert_array_equal(test.features, reference.features)
        assert set(test.labels) == {0, 1}


def test_training_tables():
    for action in ACTIONS:
        train = datasets.shape_train(action)
        positives = datasets.shape_anchor_examples(action)
        negatives = datasets.shape_anchor_examples(action, suitable=False)
        assert train.features.shape[1] == 640 and np.isfinite(train.features).all()
        suitable = {n for n, y in zip(train.objects, train.labels) if y == 1}
        assert suitable <= set(positives.objects)
        assert not set(negatives.objects) & suitable


def test_known_leakage_and_the_clean_protocol():
    test = datasets.test_object_names()
    hit = datasets.shape_train("hit")
    leaked = {(n, int(y)) for n, y in zip(hit.objects, hit.labels) if n in test}
    assert leaked == {("rake_16.ply", 0), ("scoop_25.ply", 0), ("scoop_65.ply", 0)}
    assert set(datasets.shape_anchor_examples("poke").objects) & test == {"poke_12.ply",
                                                                          "poke_92.ply"}
    assert set(datasets.shape_anchor_examples("scoop").objects) & test == {
        "scoop_121.ply", "scoop_142.ply", "scoop_25.ply", "scoop_65.ply"}
    for action in ACTIONS:
        assert not set(datasets.shape_train(action, clean=True).objects) & test
        assert not set(datasets.shape_anchor_examples(action, clean=True).objects) & test
    assert len(datasets.shape_train("hit", clean=True)) == len(hit) - 3


def test_material_test_set_has_58_readings():
    scans = datasets.material_test()
    assert scans.spectra.shape == (58, 331)
    assert collections.Counter(scans.materials) == {"plastic": 19, "foam": 14, "wood": 12,
                                                    "metal": 11, "paper": 2}
    np.testing.assert_array_equal(scans.wavelengths[[0, -1]], [740, 1070])


def test_everyday_objects_hold_the_14_foam_objects():
    scans = datasets.everyday_materials()
    assert len(scans) == 360
    foam = {o for o, m in zip(scans.objects, scans.materials) if m == "foam"}
    assert len(foam) == 14


def test_real_objects_with_ground_truth():
    real = datasets.real_objects()
    assert len(real.names) == 30 and real.spectra.shape == (30, 331) and real.esf.shape == (30, 640)
    assert np.isfinite(real.esf).all()  # the UTF-7 escaped table decoded in full
    assert set(real.materials) == {"wood", "metal", "plastic", "paper"}
    assert real.actions[real.names.index("Wooden_rake")] == ("rake", "poke")
    for action in ACTIONS:
        assert len(real.correct_for(action)) >= 6
    assert all(p.is_file() for p in real.cloud_paths)


def test_every_cloud_is_readable_with_the_manifest_point_count():
    entries = {e.local: e for e in fetch.read_manifest()}
    clouds = datasets.training_cloud_paths()
    assert len(clouds) == 549
    for path in clouds + datasets.real_objects().cloud_paths:
        points = read_points(path)
        entry = entries[str(path.relative_to(datasets.data_root()))]
        if entry.original_points is not None:  # reduced copy or full-size original
            assert len(points) in (min(entry.original_points, 8192), entry.original_points)
    for name in datasets.test_object_names():
        assert datasets.cloud_path(name).is_file()


@pytest.mark.parametrize("action", ACTIONS)
def test_released_shape_anchors_are_reproduced_from_weights_and_scalers(action):
    examples = Features("esf", datasets.shape_anchor_examples(action).features)
    for model in (published.read_released("shape", action), published.load("shape", action)):
        np.testing.assert_allclose(model.embed(examples), model.anchor_embeddings_, atol=1e-5,
                                   rtol=0)
        assert model.config.distance == "squared"


@pytest.mark.parametrize("action", ACTIONS)
def test_converted_material_models_equal_the_released_files(action):
    released = published.read_released("material", action)
    converted = published.load("material", action)
    assert converted.config.distance == "absolute"
    assert converted.feature_kind_ == "spectrum-derivative"
    np.testing.assert_array_equal(converted.anchor_embeddings_, released.anchor_embeddings_)
    np.testing.assert_array_equal(converted.scaler_.scale, released.scaler_.scale)
    for a, b in zip(converted.base_.kernels + converted.base_.biases,
                    released.base_.kernels + released.base_.biases):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(converted.head_kernel_, released.head_kernel_)
    np.testing.assert_array_equal(converted.head_bias_, released.head_bias_)


def test_zero_variance_features_keep_unit_scale():
    scaler = published.load("shape", "cut").scaler_
    assert (scaler.scale == 1).sum() == 25  # use scale_, not sqrt(var_) (docs/authors-data.md)


def test_missing_data_says_to_run_make_data(tmp_path, monkeypatch):
    monkeypatch.setenv("TOOLSUB_DATA_DIR", str(tmp_path))
    with pytest.raises(MissingDataError, match="make data.*shape_labels.csv"):
        datasets.shape_train("cut")   # or the clouds and a labels table (test_dataset_from_clouds)
    with pytest.raises(MissingDataError, match="make data"):
        published.load("shape", "cut")
    with pytest.raises(UnknownActionError):
        datasets.shape_train("dig")
