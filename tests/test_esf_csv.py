import numpy as np
import pytest

from factories import esf_text
from toolsub.errors import DataFormatError
from toolsub.io.esf_csv import read_esf_csv, write_esf_csv


@pytest.fixture
def features(rng):
    return rng.uniform(0, 0.02, size=(4, 640)).astype(np.float32).astype(np.float64)


def table_file(tmp_path, text, name="esf.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_reads_labelled_table(tmp_path, features):
    path = table_file(tmp_path, esf_text(["a.ply", "b.ply", "c.ply", "d.ply"], features,
                                         labels=[1, 0, 1, 1]))
    table = read_esf_csv(path)
    assert table.objects == ["a.ply", "b.ply", "c.ply", "d.ply"]
    np.testing.assert_array_equal(table.labels, [1, 0, 1, 1])
    np.testing.assert_array_equal(table.features, features)


def test_reads_unlabelled_table(tmp_path, features):
    table = read_esf_csv(table_file(tmp_path, esf_text(list("abcd"), features)))
    assert table.labels is None and table.features.shape == (4, 640)


def test_utf7_escaped_file_is_decoded(tmp_path, features):
    # What a spreadsheet did to shape_real_world_test.csv: '_' -> '+AF8-', '-' -> '+AC0-'.
    features[0, 0] = 2.13534e-05
    text = esf_text(["Blue_tin.ply", "b.ply", "c.ply", "d.ply"], features)
    escaped = text.replace("_", "+AF8-").replace("e-05", "E+AC0-05")
    table = read_esf_csv(table_file(tmp_path, escaped))
    assert table.objects[0] == "Blue_tin.ply"
    assert table.features[0, 0] == pytest.approx(2.13534e-05)


def test_real_plus_signs_are_not_decoded(tmp_path, features):
    features[1, 3] = 1.5e+05
    text = esf_text(["a+b.ply", "c-d.ply", "e.ply", "f.ply"], features).replace("150000.0",
                                                                               "1.5e+05")
    table = read_esf_csv(table_file(tmp_path, text))
    assert table.objects[:2] == ["a+b.ply", "c-d.ply"]
    assert table.features[1, 3] == 1.5e+05


def test_forced_utf8_leaves_escapes_alone(tmp_path, features):
    text = esf_text(["Blue+AF8-tin.ply", "b", "c", "d"], features)
    table = read_esf_csv(table_file(tmp_path, text), encoding="utf-8")
    assert table.objects[0] == "Blue+AF8-tin.ply"


def test_wrong_feature_count(tmp_path, features):
    path = table_file(tmp_path, esf_text(list("abcd"), features[:, :600]))
    with pytest.raises(DataFormatError, match="esf.csv, line 1: 600 feature columns, expected 640"):
        read_esf_csv(path)
    assert read_esf_csv(path, n_features=None).features.shape == (4, 600)


def test_bad_header(tmp_path, features):
    text = esf_text(list("abcd"), features).replace("Feature7,", "Feature8,", 1)
    with pytest.raises(DataFormatError, match="column 8 is 'Feature8', expected 'Feature7'"):
        read_esf_csv(table_file(tmp_path, text))
    with pytest.raises(DataFormatError, match="first column must be 'Object'"):
        read_esf_csv(table_file(tmp_path, "Name,Feature1\nx,1\n"))


def test_non_number_names_line_and_feature(tmp_path, features):
    lines = esf_text(list("abcd"), features).splitlines()
    cells = lines[2].split(",")
    cells[10] = "x"
    lines[2] = ",".join(cells)
    with pytest.raises(DataFormatError, match=r"line 3, field 'Feature10': not a number"):
        read_esf_csv(table_file(tmp_path, "\n".join(lines)))


def test_nan_and_bad_label(tmp_path, features):
    features[2, 5] = np.nan
    with pytest.raises(DataFormatError, match=r"line 4, field 'Feature6': non-finite"):
        read_esf_csv(table_file(tmp_path, esf_text(list("abcd"), features)))
    with pytest.raises(DataFormatError, match="line 2, field 'Label': label must be 0 or 1"):
        read_esf_csv(table_file(tmp_path, esf_text(list("abcd"), features, labels=[2, 0, 1, 1])))


def test_ragged_and_empty(tmp_path, features):
    lines = esf_text(list("abcd"), features).splitlines()
    lines[1] += ",0.1"
    with pytest.raises(DataFormatError, match="line 2: the row has 642 columns"):
        read_esf_csv(table_file(tmp_path, "\n".join(lines)))
    with pytest.raises(DataFormatError, match="empty"):
        read_esf_csv(table_file(tmp_path, ""))
    with pytest.raises(DataFormatError, match="no rows"):
        read_esf_csv(table_file(tmp_path, lines[0] + "\n"))


def test_write_round_trips_float32_exactly(tmp_path, features):
    values = features.astype(np.float32)
    write_esf_csv(tmp_path / "out.csv", list("abcd"), values, labels=np.array([1, 0, 0, 1]))
    table = read_esf_csv(tmp_path / "out.csv")
    np.testing.assert_array_equal(table.features.astype(np.float32), values)
    np.testing.assert_array_equal(table.labels, [1, 0, 0, 1])
    assert not list(tmp_path.glob("*.part"))


def test_a_subset_keeps_the_rows_asked_for_in_their_order():
    from toolsub.io.esf_csv import EsfTable

    table = EsfTable(["a", "b", "c"], np.arange(9.0).reshape(3, 3), np.array([1, 0, 1]))
    picked = table.subset([2, 0])
    assert picked.objects == ["c", "a"] and picked.labels.tolist() == [1, 1]
    np.testing.assert_array_equal(picked.features, [[6, 7, 8], [0, 1, 2]])
    masked = table.subset(np.array([False, True, True]))
    assert masked.objects == ["b", "c"]
    assert EsfTable(["a"], np.zeros((1, 3))).subset([0]).labels is None
    assert len(table.subset([])) == 0
