"""A data set of clouds and a labels table (no ESF tables): datasets computes the ESF rows
itself, caches them by cloud content, and says what is missing in a half-made data set."""

import shutil

import numpy as np
import pytest
from factories import esf_text, write_cloud_dataset, write_shape_dataset

import toolsub.features.esf
from toolsub import datasets
from toolsub.actions import ACTIONS
from toolsub.errors import DataFormatError, MissingDataError

PER_CLASS, TESTS = 2, 2
CLOUDS = len(ACTIONS) * (2 * PER_CLASS + TESTS)


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """The same made-up clouds twice: with the ESF tables, and with shape_labels.csv only."""
    base = tmp_path_factory.mktemp("made")
    tables = write_shape_dataset(base / "tables", np.random.default_rng(5), PER_CLASS, TESTS)
    clouds = write_cloud_dataset(base / "clouds", np.random.default_rng(5), PER_CLASS, TESTS)
    return tables, clouds


@pytest.fixture
def computed(monkeypatch, tmp_path):
    """Counts the clouds whose ESF is computed, with an empty ESF cache in tmp_path."""
    monkeypatch.setenv("TOOLSUB_CACHE", str(tmp_path / "cache"))
    real, count = toolsub.features.esf.esf_many, []

    def counting(clouds, *args, **kwargs):
        clouds = list(clouds)
        count.append(len(clouds))
        return real(clouds, *args, **kwargs)

    monkeypatch.setattr(toolsub.features.esf, "esf_many", counting)
    return count


def copy(made, tmp_path):
    """A copy of the clouds-only data set to edit."""
    return shutil.copytree(made[1], tmp_path / "data")


def all_tables():
    out = {"objects": datasets.shape_test_objects()}
    for action in ACTIONS:
        out[f"train-{action}"] = datasets.shape_train(action)
        out[f"clean-{action}"] = datasets.shape_train(action, clean=True)
        out[f"test-{action}"] = datasets.shape_test(action)
    return out


def test_tables_from_clouds_equal_the_esf_tables_and_are_cached(made, computed, tmp_path):
    tables, clouds = made
    assert not (clouds / "shape_data").exists() and (clouds / "shape_labels.csv").is_file()
    with datasets.using_data_root(tables):
        expected = all_tables()
    assert sum(computed) == 0                     # the ESF tables are read, nothing computed
    with datasets.using_data_root(clouds):
        got = all_tables()
        assert sum(computed) == CLOUDS            # every cloud described once
        assert len(list((tmp_path / "cache" / "esf").glob("*.npy"))) == CLOUDS
        again = all_tables()                      # a second load: all from the cache
        assert sum(computed) == CLOUDS
    for key, table in expected.items():
        for result in (got[key], again[key]):
            assert result.objects == table.objects, key
            assert result.features.shape == (len(table), 640)
            np.testing.assert_array_equal(result.features, table.features)
            if table.labels is None:
                assert result.labels is None
            else:
                np.testing.assert_array_equal(result.labels, table.labels)
    assert len(got["objects"]) == len(ACTIONS) * TESTS
    assert set(got["test-cut"].labels) == {0, 1}
    assert all(got[f"test-{a}"].objects == got["objects"].objects for a in ACTIONS)


def test_anchor_examples_default_to_the_training_rows(made, computed, tmp_path):
    data = copy(made, tmp_path)
    with open(data / "shape_labels.csv", "a") as fh:
        fh.write("hit_0.ply,poke,anchor,1\nflip_1.ply,poke,anchor,0\n")
    with datasets.using_data_root(data):
        train = datasets.shape_train("cut")
        good = datasets.shape_anchor_examples("cut")
        bad = datasets.shape_anchor_examples("cut", suitable=False)
        assert good.objects == [n for n, y in zip(train.objects, train.labels) if y == 1]
        assert bad.objects == [n for n, y in zip(train.objects, train.labels) if y == 0]
        assert set(good.labels) == {1} and set(bad.labels) == {0}
        # anchor rows, where an action has them, are its anchor examples
        assert datasets.shape_anchor_examples("poke").objects == ["hit_0.ply"]
        assert datasets.shape_anchor_examples("poke", suitable=False).objects == ["flip_1.ply"]
        assert datasets.shape_anchor_examples("poke").features.shape == (1, 640)


def test_clean_protocol_and_clouds_in_any_folder(made, computed, tmp_path):
    data = copy(made, tmp_path)
    # A cloud whose name does not start with its folder's action, and a leaked test object.
    (data / "point_clouds" / "CUT" / "cut_0.ply").rename(data / "point_clouds" / "CUT" /
                                                         "knife.ply")
    labels = (data / "shape_labels.csv").read_text().replace("cut_0.ply", "knife.ply")
    test_object = first_test_object(labels)
    (data / "shape_labels.csv").write_text(labels + f"{test_object},hit,train,0\n")
    with datasets.using_data_root(data):
        assert datasets.cloud_path("knife.ply") == data / "point_clouds" / "CUT" / "knife.ply"
        assert datasets.shape_train("cut").objects[0] == "knife.ply"
        assert test_object in datasets.shape_train("hit").objects
        assert test_object not in datasets.shape_train("hit", clean=True).objects
        assert len(datasets.shape_train("hit", clean=True)) == 2 * PER_CLASS


def first_test_object(labels_text: str) -> str:
    return next(line.split(",")[0] for line in labels_text.splitlines() if ",test," in line)


def test_esf_tables_present_stay_what_is_used(made, computed, tmp_path):
    data = copy(made, tmp_path)
    table = data / "shape_data" / "cut" / "esf_cut_train.csv"
    table.parent.mkdir(parents=True)
    table.write_text(esf_text(["cut_0.ply"], np.full((1, 640), 1 / 640), [1]))
    with datasets.using_data_root(data):
        train = datasets.shape_train("cut")
        assert train.objects == ["cut_0.ply"] and train.features[0, 0] == 1 / 640
        assert sum(computed) == 0
        assert len(datasets.shape_train("flip")) == 2 * PER_CLASS  # no table: the clouds
        assert sum(computed) == 2 * PER_CLASS


def test_a_changed_cloud_is_described_again(made, computed, tmp_path):
    data = copy(made, tmp_path)
    with datasets.using_data_root(data):
        before = datasets.shape_train("cut")
        cloud = data / "point_clouds" / "CUT" / "cut_1.ply"
        cloud.write_bytes(cloud.read_bytes().replace(b"made by the tests", b"edited"))
        after = datasets.shape_train("cut")
    assert computed == [2 * PER_CLASS, 1]
    np.testing.assert_array_equal(before.features, after.features)  # the same points


def test_clouds_without_labels_table_say_what_to_write(made, tmp_path):
    data = copy(made, tmp_path)
    (data / "shape_labels.csv").unlink()
    with datasets.using_data_root(data):
        with pytest.raises(MissingDataError, match=r"esf_cut_train\.csv is missing.*make data"
                                                   r".*shape_labels\.csv"):
            datasets.shape_train("cut")
        with pytest.raises(MissingDataError, match=r"shape_synthetic_test\.csv is missing"):
            datasets.shape_test_objects()


def test_a_missing_cloud_is_named_with_its_labels_line(made, computed, tmp_path):
    data = copy(made, tmp_path)
    (data / "point_clouds" / "FLIP" / "flip_2.ply").unlink()
    line = (data / "shape_labels.csv").read_text().splitlines().index(
        "flip_2.ply,flip,train,1") + 1
    with datasets.using_data_root(data):
        datasets.shape_train("cut")  # other actions' tables still load
        with pytest.raises(MissingDataError) as error:
            datasets.shape_train("flip")
    message = str(error.value)
    assert str(data / "point_clouds" / "FLIP" / "flip_2.ply") in message
    assert f"line {line}" in message and "remove its rows" in message
    assert sum(computed) == 2 * PER_CLASS


@pytest.mark.parametrize("edit, error, match", [
    (lambda t: t.replace("name,action,split,label", "name,action,label"), DataFormatError,
     r"shape_labels\.csv, line 1: .*split missing"),
    (lambda t: t.replace(",train,1", ",train,yes", 1), DataFormatError,
     r"line 2, field 'label': label must be 0 or 1"),
    (lambda t: t.replace(",train,", ",training,", 1), DataFormatError, r"field 'split'"),
    (lambda t: t.replace(",cut,", ",dig,", 1), DataFormatError, r"field 'action'.*dig"),
    (lambda t: t.replace("cut_0.ply", "cut_0", 1), DataFormatError, r"not a cloud's file"),
    (lambda t: "\n".join(r for r in t.splitlines() if ",hit,train," not in r) + "\n",
     DataFormatError, r"action hit: no train rows; experiment 1 trains each action on train "
                      r"rows of both labels"),
    (lambda t: "\n".join(r for r in t.splitlines()
                         if not r.startswith("cut_t4.ply,poke,")) + "\n",
     DataFormatError, r"cut_t4\.ply have no row for action poke"),
    (lambda t: t + t.splitlines()[1] + "\n", DataFormatError, r"twice \(also line 2\)"),
])
def test_a_bad_labels_table_names_the_file_and_line(made, tmp_path, edit, error, match):
    data = copy(made, tmp_path)
    path = data / "shape_labels.csv"
    path.write_text(edit(path.read_text()))
    with datasets.using_data_root(data), pytest.raises(error, match=match):
        datasets.shape_train("hit")
