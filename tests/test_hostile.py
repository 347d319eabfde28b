"""Every hostile input the hostile-input issue lists, as a regression test: one clear error
naming the file, no other exception, nothing written half-way, memory and time bounded."""

import os
import pickle
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from factories import peak_memory_kb, scio_text, write_large_ascii_cloud, write_ply
from toolsub.cli import main
from toolsub.errors import DataFormatError, ToolsubError
from toolsub.io.esf_csv import read_esf_csv
from toolsub.io.legacy import read_legacy_pickle, read_legacy_scaler
from toolsub.io.npz_store import load_npz, save_npz
from toolsub.io.ply import read_points
from toolsub.io.scio import read_scio
from toolsub.models import load_scorer

HEADER = "ply\nformat {fmt} 1.0\n"


def ply_bytes(header: str, body: bytes = b"") -> bytes:
    return header.encode() + b"end_header\n" + body


def xyz_block(n=4, dtype="<f4") -> bytes:
    return np.arange(3 * n, dtype=dtype).tobytes()


VERTEX = "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"


# --- PLY -------------------------------------------------------------------------------------

@pytest.mark.parametrize("header, body, problem", [
    (HEADER.format(fmt="binary_little_endian") + VERTEX + "element camera 1\n", xyz_block(),
     "no properties"),
    (HEADER.format(fmt="binary_little_endian") + VERTEX + VERTEX, xyz_block() * 2,
     "declared twice"),
    (HEADER.format(fmt="binary_little_endian") +
     "element vertex 4\nproperty float x\nproperty float x\nproperty float y\n"
     "property float z\n", xyz_block(4) + xyz_block(4)[:16], "declared twice"),
    (HEADER.format(fmt="binary_little_endian") + "element face 1\n"
     "property list uint int vertex_indices\n" + VERTEX,
     np.array([2 ** 32 - 1], "<u4").tobytes() + xyz_block(), "truncated"),
    (HEADER.format(fmt="binary_little_endian") +
     "element vertex 0\nproperty float x\nproperty float y\nproperty float z\n", b"", "empty"),
])
def test_malformed_ply_elements_are_named(tmp_path, header, body, problem):
    path = tmp_path / "bad.ply"
    path.write_bytes(ply_bytes(header, body))
    with pytest.raises(DataFormatError, match=problem) as info:
        read_points(path)
    assert str(path) in str(info.value)


def test_end_header_inside_a_comment_does_not_end_the_header(tmp_path):
    header = HEADER.format(fmt="binary_little_endian") + \
        "comment written by a tool that mentions end_header here\n" + VERTEX
    path = tmp_path / "c.ply"
    path.write_bytes(ply_bytes(header, xyz_block()))
    np.testing.assert_array_equal(read_points(path),
                                  np.arange(12, dtype=np.float32).reshape(4, 3))


def test_a_large_file_that_is_not_ply_is_refused_without_reading_it(tmp_path):
    path = tmp_path / "huge.ply"
    with open(path, "wb") as fh:
        fh.write(b"this is not a point cloud\n")
        fh.truncate(2_200_000_000)               # sparse: costs no disk
    start = time.perf_counter()
    with pytest.raises(DataFormatError, match="not a PLY"):
        read_points(path)
    assert time.perf_counter() - start < 1


def test_many_faces_after_the_vertices_are_not_walked(tmp_path):
    count = 20_000_000
    header = (HEADER.format(fmt="binary_little_endian") + VERTEX +
              f"element face {count}\nproperty list uchar int vertex_indices\n")
    lengths = np.zeros(count, np.uint8)
    lengths[1] = 0                               # lists of varying length would force a walk
    path = tmp_path / "faces.ply"
    path.write_bytes(ply_bytes(header, xyz_block()) + lengths.tobytes())
    start = time.perf_counter()
    assert read_points(path).shape == (4, 3)
    assert time.perf_counter() - start < 2


@pytest.mark.parametrize("special", ["/dev/zero", "fifo", "folder"])
def test_devices_pipes_and_folders_are_refused_at_once(tmp_path, special):
    if special == "fifo":
        special = tmp_path / "pipe.ply"
        os.mkfifo(special)
    elif special == "folder":
        special = tmp_path
    for reader in (read_points, read_scio, read_esf_csv):
        with pytest.raises(DataFormatError, match="regular file|folder"):
            reader(special)


@pytest.mark.slow
def test_a_100_mb_ascii_cloud_reads_in_under_1_gb(tmp_path):
    n = 3_300_000
    path = write_large_ascii_cloud(tmp_path / "big.ply", n)
    assert path.stat().st_size > 100_000_000
    out, peak = peak_memory_kb(f"from toolsub.io.ply import read_points\n"
                               f"print(read_points({str(path)!r}).shape)")
    assert f"({n}, 3)" in out and peak < 1_000_000


# --- toolsub esf -----------------------------------------------------------------------------

@pytest.fixture
def clouds(tmp_path):
    rng = np.random.default_rng(1)
    good = write_ply(tmp_path / "in" / "good.ply", rng.normal(size=(200, 3)).astype(np.float32))
    write_ply(tmp_path / "in" / "line.ply",
              np.outer(np.arange(50), [1, 2, 3]).astype(np.float32))
    (tmp_path / "in" / "broken.ply").write_bytes(b"ply\nformat ascii 1.0\nend_header\n")
    return good.parent


def test_esf_reports_each_bad_file_once_and_keeps_the_good(tmp_path, clouds, capsys):
    out = tmp_path / "out.csv"
    assert main(["esf", str(clouds), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3                              # two files, one count line
    assert all(line.startswith("toolsub: ") for line in err)
    assert sum(str(clouds / "line.ply") in line for line in err) == 1
    assert "2 of 3 files failed" in err[-1] and "RuntimeWarning" not in "".join(err)
    assert read_esf_csv(out).objects == ["good.ply"]


@pytest.mark.parametrize("target", ["missing/out.csv", "", "folder"])
def test_esf_refuses_an_output_it_cannot_write_before_working(tmp_path, clouds, capsys,
                                                               target):
    if target == "folder":
        (tmp_path / "folder").mkdir()
    output = str(tmp_path / target) if target else ""
    assert main(["esf", str(clouds / "good.ply"), "-o", output]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not list(tmp_path.rglob("*.part"))


# --- CSV readers -----------------------------------------------------------------------------

def scio(tmp_path, objects, materials, spectra=None, **kw) -> Path:
    spectra = np.full((len(objects), 331), 0.5) if spectra is None else spectra
    path = tmp_path / "scans.csv"
    path.write_text(scio_text(objects, materials, spectra, **kw))
    return path


@pytest.mark.parametrize("damage, problem", [
    (lambda t: t.replace("0.5", "0." + "5" * 140_000, 1), "longer than"),
    (lambda t: t.replace("yellow", '"yellow', 1), "CSV|row"),
    (lambda t: t.replace("yellow", "yel\rlow", 1), "carriage return"),
])
def test_csv_damage_is_a_format_error(tmp_path, damage, problem):
    path = scio(tmp_path, ["yellow", "blue"], ["foam", "metal"])
    path.write_text(damage(path.read_text()), newline="")
    with pytest.raises(DataFormatError, match=problem):
        read_scio(path)


def test_classic_mac_line_endings_are_read(tmp_path):
    path = scio(tmp_path, ["yellow", "blue"], ["foam", "metal"])
    path.write_bytes(path.read_bytes().replace(b"\r\n", b"\n").replace(b"\n", b"\r"))
    assert read_scio(path).objects == ["yellow", "blue"]


def test_merged_scio_rows_and_empty_materials_are_refused(tmp_path):
    path = scio(tmp_path, ["a", "b", "c"], ["foam", "metal", "wood"])
    lines = path.read_text().splitlines()
    merged = lines[:-2] + [lines[-2] + "," + lines[-1]]
    path.write_text("\n".join(merged) + "\n")
    with pytest.raises(DataFormatError, match="columns"):
        read_scio(path)
    path = scio(tmp_path, ["a", "b"], ["foam", ""])
    with pytest.raises(DataFormatError, match="empty material"):
        read_scio(path)


def test_esf_table_with_a_huge_cell(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("Object,Feature1\nx," + "1" * 200_000 + "\n")
    with pytest.raises(DataFormatError, match="longer than"):
        read_esf_csv(path, n_features=None)


# --- pickles and npz files -------------------------------------------------------------------

def test_a_tiny_pickle_announcing_a_huge_array_allocates_nothing(tmp_path):
    payload = (b"\x80\x02cnumpy.core.multiarray\n_reconstruct\nq\x00cnumpy\nndarray\nq\x01"
               b"J\x00\x00\x00\x00\x85q\x02c_codecs\nencode\nq\x03X\x01\x00\x00\x00bq\x04"
               b"X\x06\x00\x00\x00latin1q\x05\x86q\x06Rq\x07\x87q\x08Rq\x09")
    # Replace the shape (0,) by (700000000,): 700 MB reserved by a 150-byte file.
    payload = payload.replace(b"J\x00\x00\x00\x00\x85", b"J\x00\x27\xb9\x29\x85")
    path = tmp_path / "p.pkl"
    path.write_bytes(payload + b".")
    out, peak = peak_memory_kb(
        "from toolsub.io.legacy import read_legacy_pickle\n"
        "from toolsub.errors import DataFormatError\n"
        f"try:\n    read_legacy_pickle({str(path)!r})\nexcept DataFormatError as e:\n"
        "    print('REFUSED', e)\n")
    assert "REFUSED" in out and "more than" in out and peak < 400_000


def test_array_state_that_disagrees_with_its_data_is_refused(tmp_path):
    raw = pickle.dumps(np.arange(4.0), protocol=2)
    assert raw.count(b"K\x04\x85") == 1
    path = tmp_path / "a.pkl"
    path.write_bytes(raw.replace(b"K\x04\x85", b"K\x08\x85"))   # shape (8,), data of 4
    with pytest.raises(DataFormatError):
        read_legacy_pickle(path)
    with pytest.raises(DataFormatError):
        read_legacy_scaler(path)


@pytest.fixture
def saved_scorer(tmp_path):
    from toolsub.models import SuperquadricNeighbourVoteScorer

    rng = np.random.default_rng(0)
    scorer = SuperquadricNeighbourVoteScorer(k=3).fit(rng.normal(size=(12, 4)), np.arange(12) % 2)
    scorer.save(tmp_path / "s.npz")
    return tmp_path / "s.npz"


@pytest.mark.parametrize("change", ["drop scale", "nan examples", "zero scale", "bad meta",
                                    "wrong labels"])
def test_malformed_scorer_files_are_format_errors(tmp_path, saved_scorer, change):
    arrays, meta = load_npz(saved_scorer)
    if change == "drop scale":
        del arrays["scaler_scale"]
    elif change == "nan examples":
        arrays["examples"][0, 0] = np.nan
    elif change == "zero scale":
        arrays["scaler_scale"][1] = 0
    elif change == "bad meta":
        meta["params"] = ["not", "a", "dict"]
    else:
        arrays["labels"] = arrays["labels"][:3]
    save_npz(tmp_path / "bad.npz", arrays, meta)
    with pytest.raises(DataFormatError, match="bad.npz"):
        load_scorer(tmp_path / "bad.npz")


@pytest.mark.slow
def test_an_npz_member_that_inflates_past_the_limit_is_refused_unread(tmp_path):
    # 600 MB of zeros in a file of under a megabyte, over twice the limit of a member
    # (limits.NPZ_MAX_MEMBER_BYTES): a bomb of gigabytes is refused by the same test of the
    # member's declared size, and took 20 s to write.
    path = tmp_path / "bomb.npz"
    header = b"\x93NUMPY\x01\x00v\x00{'descr': '<f8', 'fortran_order': False, " \
             b"'shape': (75000000,), }" + b" " * 47 + b"\n"
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        with archive.open("kernel.npy", "w", force_zip64=True) as member:
            member.write(header)
            zeros = bytes(1 << 24)
            for _ in range(600_000_000 // len(zeros)):
                member.write(zeros)
    assert path.stat().st_size < 10_000_000
    start = time.perf_counter()
    with pytest.raises(DataFormatError, match="inflated"):
        load_npz(path)
    assert time.perf_counter() - start < 1


def test_errors_are_toolsub_errors():
    assert issubclass(DataFormatError, ToolsubError) and issubclass(DataFormatError, ValueError)
