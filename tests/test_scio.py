import numpy as np
import pytest

from factories import scio_text
from toolsub.errors import DataFormatError
from toolsub.io.scio import parse_action_list, read_scio


def export(tmp_path, text, name="scan.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture
def spectra(rng):
    return rng.uniform(0, 1, size=(3, 331))


@pytest.mark.parametrize("column", ["Object", "Object_name", "Object Name"])
def test_reads_objects_materials_and_spectra(tmp_path, spectra, column):
    text = scio_text(["cup", "spoon", "Blue_tin"], ["Foam", "metal ", "Plastic"], spectra,
                     object_column=column)
    scans = read_scio(export(tmp_path, text))
    assert scans.objects == ["cup", "spoon", "Blue_tin"]
    assert scans.materials == ["foam", "metal", "plastic"]
    assert scans.actions is None
    np.testing.assert_array_equal(scans.spectra, spectra)
    np.testing.assert_array_equal(scans.wavelengths, np.arange(740, 1071))
    assert scans.metadata["num_wavelengths"] == "331"


def test_other_spectrum_kinds(tmp_path, spectra):
    path = export(tmp_path, scio_text(["a", "b", "c"], ["wood"] * 3, spectra))
    np.testing.assert_allclose(read_scio(path, kind="wr_raw").spectra, spectra * 2)
    np.testing.assert_allclose(read_scio(path, kind="sample_raw").spectra, spectra * 3)


def test_action_column(tmp_path, spectra):
    text = scio_text(["a", "b", "c"], ["wood"] * 3, spectra,
                     actions=["flip", "[rake, poke]", "[Hit, scoop]"])
    scans = read_scio(export(tmp_path, text))
    assert scans.actions == [("flip",), ("rake", "poke"), ("hit", "scoop")]


def test_padding_rows_are_ignored(tmp_path, spectra):
    text = scio_text(["a", "b", "c"], ["wood"] * 3, spectra) + ",,,,\n\n"
    assert len(read_scio(export(tmp_path, text))) == 3


def test_wrong_spectrum_length(tmp_path, rng):
    path = export(tmp_path, scio_text(["a"], ["wood"], rng.uniform(size=(1, 330))))
    with pytest.raises(DataFormatError, match=r"scan\.csv, line 11: the spectrum has 330 bands, "
                                              r"expected 331"):
        read_scio(path)
    assert read_scio(path, expected_bands=None).spectra.shape == (1, 330)


def test_declared_band_count_must_match_header(tmp_path, spectra):
    path = export(tmp_path, scio_text(["a", "b", "c"], ["wood"] * 3, spectra,
                                      declared_bands=400))
    with pytest.raises(DataFormatError, match="num_wavelengths says 400"):
        read_scio(path)


def test_non_numeric_value_names_line_and_column(tmp_path, spectra):
    text = scio_text(["a", "b", "c"], ["wood"] * 3, spectra)
    lines = text.splitlines()
    cells = lines[13].split(",")
    cells[10 + 5] = "oops"
    lines[13] = ",".join(cells)
    with pytest.raises(DataFormatError, match=r"line 14, field 'spectrum_5 \+ 740': not a number"):
        read_scio(export(tmp_path, "\n".join(lines)))


def test_nan_value_rejected(tmp_path, spectra):
    spectra[1, 20] = np.nan
    with pytest.raises(DataFormatError, match="line 14.*non-finite"):
        read_scio(export(tmp_path, scio_text(["a", "b", "c"], ["wood"] * 3, spectra)))


def test_missing_object_column(tmp_path, spectra):
    text = scio_text(["a", "b", "c"], ["wood"] * 3, spectra, object_column="Thing")
    with pytest.raises(DataFormatError, match="line 11: no object column"):
        read_scio(export(tmp_path, text))


def test_header_too_early(tmp_path, spectra):
    text = "\n".join(scio_text(["a"], ["wood"], spectra[:1]).splitlines()[1:])
    with pytest.raises(DataFormatError, match="after 9 metadata rows"):
        read_scio(export(tmp_path, text))


def test_short_row(tmp_path, spectra):
    text = scio_text(["a", "b", "c"], ["wood"] * 3, spectra)
    lines = text.splitlines()
    lines[12] = ",".join(lines[12].split(",")[:100])
    with pytest.raises(DataFormatError, match="line 13: the row has 100 columns"):
        read_scio(export(tmp_path, "\n".join(lines)))


def test_no_readings(tmp_path, spectra):
    text = "\n".join(scio_text(["a"], ["wood"], spectra[:1]).splitlines()[:12])
    with pytest.raises(DataFormatError, match="no readings"):
        read_scio(export(tmp_path, text))


def test_too_short(tmp_path):
    with pytest.raises(DataFormatError, match="too short"):
        read_scio(export(tmp_path, "name, x\n"))


def test_unbalanced_action_list():
    with pytest.raises(DataFormatError, match="unbalanced"):
        parse_action_list("[hit, scoop")
