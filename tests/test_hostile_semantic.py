"""The second round of hostile input (issue 19): the semantic cases a byte mutator does not
reach. One test (or a few) per class; the fuzz harness has a generator for each class."""

import os
import time
import warnings

import numpy as np
import pytest

from factories import peak_memory_kb, write_large_ascii_cloud, write_ply
from toolsub.errors import DataFormatError
from toolsub.io import limits
from toolsub.io.ply import PrecisionWarning, read_points

VERTEX = "element vertex {n}\nproperty float x\nproperty float y\nproperty float z\n"


def binary_ply(path, header_lines, body):
    path.write_bytes(("ply\nformat binary_little_endian 1.0\n" + header_lines +
                      "end_header\n").encode() + body)
    return path


def xyz(n=4):
    return np.arange(3 * n, dtype="<f4").tobytes()


# --- PLY: silent wrong answers ---------------------------------------------------------------

def test_a_double_precision_cloud_far_from_the_origin_keeps_its_shape(tmp_path):
    rng = np.random.default_rng(0)
    truth = rng.uniform(0, 0.6, (400, 3))
    path = write_ply(tmp_path / "utm.ply", truth + [5e5, 4e6, 120.0], dtype="f8")
    with warnings.catch_warnings():
        warnings.simplefilter("error")        # no precision warning: nothing is lost
        points = read_points(path)
    centred = truth - (truth.min(0) + truth.max(0)) / 2
    assert np.abs(points - centred).max() < 1e-6
    assert len(np.unique(points, axis=0)) == 400


def test_a_single_precision_cloud_far_from_the_origin_is_warned_about(tmp_path):
    truth = np.random.default_rng(1).uniform(0, 0.6, (400, 3)) + 5e5
    path = write_ply(tmp_path / "utm32.ply", truth, dtype="f4")
    with pytest.warns(PrecisionWarning, match="utm32.ply.*blurred"):
        read_points(path)


def test_an_offset_beyond_the_files_precision_is_named(tmp_path):
    truth = np.random.default_rng(2).uniform(0, 0.6, (50, 3)) + 1e30
    path = write_ply(tmp_path / "far.ply", truth, dtype="f8")
    with pytest.raises(DataFormatError, match="1e\\+30 from the origin.*near the origin"):
        read_points(path)


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
@pytest.mark.parametrize("faces", [None, [[0, 1, 2], [1, 2, 3]]])
def test_a_vertex_count_smaller_than_the_body_is_refused(tmp_path, fmt, faces):
    points = np.random.default_rng(3).normal(size=(10, 3))
    path = write_ply(tmp_path / "short.ply", points, fmt=fmt, announce=8, faces=faces)
    with pytest.raises(DataFormatError, match="short.ply.*(too small|truncated|malformed)"):
        read_points(path)


def test_ascii_records_after_the_vertices_are_counted(tmp_path):
    path = write_ply(tmp_path / "f.ply", np.eye(3) * [1, 2, 3] + 1, fmt="ascii",
                     faces=[[0, 1, 2]])
    path.write_bytes(path.read_bytes() + b"3 0 1 2\n")          # one face more than declared
    with pytest.raises(DataFormatError, match="more records than the header declares"):
        read_points(path)
    path.write_bytes(path.read_bytes()[:-len(b"3 0 1 2\n3 0 1 2\n")])  # one fewer
    with pytest.raises(DataFormatError, match="truncated.*face"):
        read_points(path)


# --- PLY: valid files that were refused ------------------------------------------------------

@pytest.mark.parametrize("fmt", ["binary_little_endian", "binary_big_endian", "ascii"])
def test_a_mesh_whose_first_face_is_a_quad_is_read(tmp_path, fmt):
    points = np.random.default_rng(4).normal(size=(6, 3))
    path = write_ply(tmp_path / "quad.ply", points, fmt=fmt,
                     faces=[[0, 1, 2, 3], [0, 1, 2], [3, 4, 5], [1, 2, 3, 4, 5]])
    np.testing.assert_allclose(read_points(path), points, rtol=1e-6)


def test_a_header_of_many_comments_is_read_up_to_the_stated_limit(tmp_path):
    comments = "".join(f"comment line {i} of a long history\n" for i in range(100_000))
    assert len(comments) > 1 << 20
    path = binary_ply(tmp_path / "c.ply", comments + VERTEX.format(n=4), xyz())
    assert read_points(path).shape == (4, 3)
    too_long = "comment " + "x" * 1000 + "\n"
    path = binary_ply(tmp_path / "d.ply", too_long * (limits.PLY_MAX_HEADER_BYTES // 1000),
                      xyz())
    with pytest.raises(DataFormatError, match="16 MiB"):
        read_points(path)


# --- PLY: time and memory --------------------------------------------------------------------

@pytest.mark.slow
def test_many_elements_and_properties_are_checked_in_linear_time(tmp_path):
    elements = "".join(f"element e{i} 1\nproperty uchar a\n" for i in range(70_000))
    path = binary_ply(tmp_path / "e.ply", elements + VERTEX.format(n=4), bytes(70_000) + xyz())
    start = time.perf_counter()
    assert read_points(path).shape == (4, 3)
    props = "".join(f"property float p{i}\n" for i in range(45_000))
    path = binary_ply(tmp_path / "p.ply", "element vertex 2\n" + props +
                      "property float x\nproperty float y\nproperty float z\n",
                      bytes(4 * 45_003 * 2))
    assert read_points(path).shape == (2, 3)
    assert time.perf_counter() - start < 5


def test_limits_on_elements_and_properties_are_named(tmp_path):
    elements = "".join(f"element e{i} 0\n" for i in range(limits.PLY_MAX_ELEMENTS + 1))
    path = binary_ply(tmp_path / "e.ply", elements + VERTEX.format(n=4), xyz())
    with pytest.raises(DataFormatError, match="100,000 elements"):
        read_points(path)


def test_variable_length_faces_before_the_vertices_are_walked_quickly(tmp_path):
    n = 5_000_000
    lengths = np.random.default_rng(5).choice([0, 1, 2], n).astype(np.uint8)
    body = np.zeros(int(n + lengths.sum()), np.uint8)
    body[np.concatenate([[0], np.cumsum(1 + lengths[:-1].astype(np.int64))])] = lengths
    path = binary_ply(tmp_path / "f.ply", f"element face {n}\nproperty list uchar uchar v\n" +
                      VERTEX.format(n=4), body.tobytes() + xyz())
    start = time.perf_counter()
    np.testing.assert_array_equal(read_points(path), np.arange(12.0).reshape(4, 3))
    assert time.perf_counter() - start < 2
    path.write_bytes(path.read_bytes()[:-13])       # the last vertex cut: the walk must say so
    with pytest.raises(DataFormatError, match="truncated"):
        read_points(path)


def test_more_varying_records_than_are_walked_is_refused_at_once(tmp_path):
    n = limits.PLY_MAX_WALKED_RECORDS + 1
    body = np.zeros(n + 1, np.uint8)
    body[1] = 0
    body[0] = 1                                   # lengths 1, 0, 0, ...: varying
    path = binary_ply(tmp_path / "f.ply", VERTEX.format(n=4) +
                      f"element face {n}\nproperty list uchar uchar v\n", xyz() + body.tobytes())
    start = time.perf_counter()
    with pytest.raises(DataFormatError, match="20,000,000 toolsub walks; remove the element"):
        read_points(path)
    assert time.perf_counter() - start < 1


@pytest.mark.slow
def test_a_100_mb_esf_table_is_read_in_memory_of_its_numbers(tmp_path):
    rng = np.random.default_rng(0)
    path = tmp_path / "big.csv"
    block = "\n".join(f"obj{i}.ply," + ",".join(f"{v:.6g}" for v in rng.uniform(size=640))
                      for i in range(1000)) + "\n"
    with open(path, "w") as fh:
        fh.write("Object," + ",".join(f"Feature{i}" for i in range(1, 641)) + "\n")
        for _ in range(16):
            fh.write(block)
    assert path.stat().st_size > 90_000_000
    out, peak = peak_memory_kb(f"from toolsub.io.esf_csv import read_esf_csv\n"
                        f"print(read_esf_csv({str(path)!r}).features.shape)")
    assert "(16000, 640)" in out and peak < 500_000      # was 1.3 GB


def test_a_sparse_ascii_file_is_refused_without_reading_it(tmp_path):
    path = tmp_path / "sparse.ply"
    with open(path, "wb") as fh:
        fh.write(b"ply\nformat ascii 1.0\n" + VERTEX.format(n=10_000_000).encode() +
                 b"end_header\n")
        fh.truncate(2_200_000_000)
    start = time.perf_counter()
    with pytest.raises(DataFormatError, match="longer than 4 MiB"):
        read_points(path)
    with open(path, "wb") as fh:
        fh.write(b"ply\nformat ascii 1.0\n" + VERTEX.format(n=100_000_000).encode() +
                 b"end_header\n")
        fh.truncate(2_200_000_000)
    with pytest.raises(DataFormatError, match="20,000,000 vertices"):
        read_points(path)
    assert time.perf_counter() - start < 1


@pytest.mark.slow
@pytest.mark.parametrize("damage", ["blank line", "bad last token"])
def test_a_100_mb_ascii_cloud_off_the_fast_path_stays_under_1_gb(tmp_path, damage):
    n = 3_300_000
    path = write_large_ascii_cloud(tmp_path / "big.ply", n, blank_line=True)
    if damage == "bad last token":
        with open(path, "r+b") as fh:
            fh.seek(-3, os.SEEK_END)
            fh.write(b"x\n")
    assert path.stat().st_size > 100_000_000
    out, peak = peak_memory_kb(f"from toolsub.io.ply import read_points\n"
                        f"try:\n    print(read_points({str(path)!r}).shape)\n"
                        f"except ValueError as e:\n    print(e)\n")
    expected = f"({n}, 3)" if damage == "blank line" else "not a number"
    assert expected in out and peak < 1_000_000


# --- SCiO exports and CSV tables -------------------------------------------------------------

def scio_file(tmp_path, n=3, name="scans.csv", **kw):
    from factories import scio_text

    spectra = np.random.default_rng(6).uniform(0.1, 0.9, (n, 331))
    path = tmp_path / name
    path.write_text(scio_text([f"obj{i}" for i in range(n)], ["wood"] * n, spectra, **kw))
    return path


def test_an_export_without_its_type_row_is_refused_not_shortened(tmp_path):
    from toolsub.io.scio import read_scio

    path = scio_file(tmp_path)
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:11] + lines[12:]))       # the type row removed
    with pytest.raises(DataFormatError, match="line 12: .*not the export's type row"):
        read_scio(path)


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "0", "-1", "one"])
def test_a_resolution_that_is_not_a_positive_number_is_refused(tmp_path, value):
    from toolsub.io.scio import read_scio

    path = scio_file(tmp_path)
    path.write_text(path.read_text().replace("wavelengths_resolution, 1",
                                             f"wavelengths_resolution, {value}"))
    with pytest.raises(DataFormatError, match="scans.csv.*wavelengths_resolution"):
        read_scio(path)


def test_an_unterminated_quote_is_named_as_such(tmp_path):
    from toolsub.io.scio import read_scio

    path = scio_file(tmp_path, n=60)
    text = path.read_text().replace("obj1,", '"obj1,', 1)
    path.write_text(text)
    with pytest.raises(DataFormatError, match="line 14: .*unterminated quote") as info:
        read_scio(path)
    assert "131,072-character" not in str(info.value)


@pytest.mark.slow
def test_a_large_export_is_read_in_memory_of_its_numbers(tmp_path):
    from factories import scio_text

    n = 1000
    text = scio_text([f"o{i}" for i in range(n)], ["wood"] * n,
                     np.random.default_rng(0).uniform(size=(n, 331)))
    head, body = "\n".join(text.split("\n", 12)[:12]) + "\n", text.split("\n", 12)[12]
    path = tmp_path / "big.csv"
    with open(path, "w") as fh:
        fh.write(head)
        for k in range(6):
            fh.write(body.replace(",o", f",k{k}o"))
    size = path.stat().st_size
    assert size > 100_000_000
    out, peak = peak_memory_kb(f"from toolsub.io.scio import read_scio\n"
                        f"print(len(read_scio({str(path)!r})))")
    assert "6000" in out and peak < 300_000          # ~3x less than the file


# --- .npz members and JSON ---------------------------------------------------------------------

def test_npz_members_are_capped_in_total_not_only_each(tmp_path):
    import zipfile

    from toolsub.io.npz_store import load_npz

    path = tmp_path / "many.npz"
    size = 100 << 20                                   # each under the member cap
    header = np.lib.format.header_data_from_array_1_0(np.zeros(1, "<f8"))
    header["shape"] = (size // 8,)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for i in range(4):
            with archive.open(f"a{i}.npy", "w", force_zip64=True) as member:
                np.lib.format.write_array_header_1_0(member, header)
                zeros = bytes(1 << 22)
                for _ in range(size // len(zeros)):
                    member.write(zeros)
    assert path.stat().st_size < 2_000_000
    start = time.perf_counter()
    with pytest.raises(DataFormatError, match="members would take .* bytes once inflated"):
        load_npz(path)
    assert time.perf_counter() - start < 1


def test_an_npy_member_announcing_more_than_it_holds_is_refused_unallocated(tmp_path):
    import zipfile

    from toolsub.io.npz_store import load_npz

    path = tmp_path / "liar.npz"
    header = np.lib.format.header_data_from_array_1_0(np.zeros(1, "<f8"))
    header["shape"] = (50_000_000,)                    # 400 MB announced, 8 bytes held
    with zipfile.ZipFile(path, "w") as archive:
        with archive.open("kernel_0.npy", "w") as member:
            np.lib.format.write_array_header_1_0(member, header)
            member.write(bytes(8))
    with pytest.raises(DataFormatError, match="announces 400,000,000 bytes"):
        load_npz(path)


@pytest.mark.parametrize("meta, problem", [
    ("[" * 100_000 + "]" * 100_000, "nested 100,000 levels"),
    ('{"a": Infinity}', "Infinity"),
    ('{"a": NaN}', "NaN"),
    ('{"a": 1e400}', "beyond double"),
    ('{"a": 1' + "0" * 400 + '}', "more than 19 digits"),
])
def test_hostile_json_is_a_format_error_not_a_traceback(tmp_path, meta, problem):
    from toolsub.io.jsonfile import loads_bounded, read_json

    with pytest.raises(DataFormatError, match=problem):
        loads_bounded(meta, "meta")
    path = tmp_path / "m.json"
    path.write_text(meta)
    with pytest.raises(DataFormatError, match="m.json.*" + problem):
        read_json(path)


@pytest.mark.parametrize("special", ["fifo", "/dev/zero"])
def test_json_from_a_fifo_or_a_device_is_refused_at_once(tmp_path, special):
    from toolsub.io.jsonfile import read_json

    path = tmp_path / "manifest.json"
    if special == "fifo":
        os.mkfifo(path)
    else:
        path.symlink_to(special)
    with pytest.raises(DataFormatError, match="not a regular file"):
        read_json(path)


# --- the docs state the limits as the code enforces them ------------------------------------

def test_the_docs_state_the_limits_the_code_enforces():
    import math
    import re
    from pathlib import Path

    section = (Path(__file__).resolve().parent.parent / "docs" / "bad-input.md").read_text()
    rows = dict(re.findall(r"^\| (.+?) \| (.+?) \|$", section, re.M))

    def size(n):
        return f"{n >> 20} MiB" if n % (1 << 20) == 0 else f"{n:,}"

    expected = {
        "PLY header (up to `end_header`)": size(limits.PLY_MAX_HEADER_BYTES),
        "PLY elements in a header": f"{limits.PLY_MAX_ELEMENTS:,}",
        "PLY properties of one element": f"{limits.PLY_MAX_PROPERTIES:,}",
        "PLY vertices of a cloud": f"{limits.PLY_MAX_VERTICES:,}",
        "one line (record) of an ASCII PLY body": size(limits.PLY_MAX_ASCII_LINE_BYTES),
        "PLY records of varying length in one element (walked one by one)":
            f"{limits.PLY_MAX_WALKED_RECORDS:,}",
        "CSV table (SCiO export, ESF table)": size(limits.TEXT_MAX_BYTES),
        "one CSV cell": f"{limits.CSV_MAX_CELL_CHARS:,} characters",
        "cells of one CSV row": f"{limits.CSV_MAX_COLUMNS:,}",
        "one `.npz` member, inflated": size(limits.NPZ_MAX_MEMBER_BYTES),
        "all members of one `.npz`, inflated": size(limits.NPZ_MAX_TOTAL_BYTES),
        "members of one `.npz`": f"{limits.NPZ_MAX_MEMBERS:,}",
        "one JSON document (manifest, model metadata)": size(limits.JSON_MAX_BYTES),
        "JSON nesting depth": f"{limits.JSON_MAX_DEPTH}",
        "digits of a JSON whole number": "19",
        "ESF draws (`--esf-draws`, a manifest's `draws`, `EsfStep`, `DescriptorStep`)":
            f"1 to {limits.MAX_ESF_DRAWS}",
        "models in one model set": f"{limits.MAX_MODELS:,}",
        "characters of a name (action, material, object, reading, cloud)":
            f"{limits.MAX_NAME_CHARS}",
        "one line of a data set's own table": size(limits.TABLE_MAX_LINE_BYTES),
        "a value of a data set's own spectrum (`spectra.csv`)":
            f"10^{round(math.log10(limits.SPECTRUM_MAX_ABS))} in size",
        "random seeds (`--seed`, a manifest's `seed`, `esf`, `EsfStep`, `DescriptorStep`)":
            f"0 to {limits.MAX_SEED:,}",
    }
    from toolsub.io.jsonfile import JSON_MAX_INT_DIGITS
    from toolsub.io.ply import _ASCII_CHUNK

    assert JSON_MAX_INT_DIGITS == 19 and _ASCII_CHUNK == limits.PLY_MAX_ASCII_LINE_BYTES
    assert {k: rows.get(k) for k in expected} == expected


def test_seeds_and_draws_have_one_check():
    assert limits.check_seed(0) == 0 and limits.check_seed(np.uint32(limits.MAX_SEED)) == \
        limits.MAX_SEED
    assert limits.check_draws(1) == 1 and limits.check_draws(limits.MAX_ESF_DRAWS) == 64
    for bad, message in ((-1, r"--seed must be in \[0, 2\*\*32 - 1\], not -1"),
                         (2 ** 32, "must be in"), (1.0, "must be a whole number"),
                         ("7", "must be a whole number"), (True, "must be a whole number")):
        with pytest.raises(ValueError, match=message):
            limits.check_seed(bad, "--seed")
    for bad, message in ((0, "draws must be from 1 to 64, not 0"), (65, "from 1 to 64"),
                         (None, "draws must be a whole number")):
        with pytest.raises(ValueError, match=message):
            limits.check_draws(bad)
