import numpy as np
import pytest

from factories import write_ply
from toolsub.errors import DataFormatError
from toolsub.io.ply import read_points

FORMATS = ["ascii", "binary_little_endian", "binary_big_endian"]


@pytest.fixture
def cloud(rng):
    return rng.normal(size=(50, 3)).astype(np.float32)


@pytest.mark.parametrize("fmt", FORMATS)
def test_reads_each_format_exactly(tmp_path, cloud, fmt):
    points = read_points(write_ply(tmp_path / "c.ply", cloud, fmt=fmt))
    assert points.dtype == np.float32 and points.shape == (50, 3)
    np.testing.assert_array_equal(points, cloud)


@pytest.mark.parametrize("fmt", FORMATS)
def test_extra_properties_camera_and_faces_are_skipped(tmp_path, cloud, fmt):
    colour = {c: np.arange(50, dtype=np.uint8) for c in ("red", "green", "blue", "alpha")}
    path = write_ply(tmp_path / "c.ply", cloud, fmt=fmt, extra=colour, camera=True,
                     faces=[[0, 1, 2], [2, 3, 4, 5]])
    np.testing.assert_array_equal(read_points(path), cloud)


def test_double_coordinates_and_normals(tmp_path, cloud):
    normals = {"nx": np.ones(50, "f4"), "ny": np.zeros(50, "f4"), "nz": np.zeros(50, "f4")}
    path = write_ply(tmp_path / "c.ply", cloud.astype(np.float64), dtype="f8", extra=normals)
    np.testing.assert_array_equal(read_points(path), cloud)


def test_constant_length_faces_are_read_in_one_view(tmp_path, cloud):
    path = write_ply(tmp_path / "c.ply", cloud, faces=[[0, 1, 2]] * 1000)
    np.testing.assert_array_equal(read_points(path), cloud)


@pytest.mark.parametrize("fmt", FORMATS)
def test_header_announcing_more_vertices_than_present(tmp_path, cloud, fmt):
    path = write_ply(tmp_path / "lie.ply", cloud, fmt=fmt, announce=60)
    with pytest.raises(DataFormatError, match=r"lie\.ply.*60 vertex records.*only 50"):
        read_points(path)


@pytest.mark.parametrize("fmt", ["binary_little_endian", "binary_big_endian"])
def test_truncated_binary_file(tmp_path, cloud, fmt):
    with pytest.raises(DataFormatError, match="truncated"):
        read_points(write_ply(tmp_path / "t.ply", cloud, fmt=fmt, truncate=5))


def test_truncated_face_element(tmp_path, cloud):
    path = write_ply(tmp_path / "t.ply", cloud, faces=[[0, 1, 2], [1, 2, 3]], truncate=3)
    with pytest.raises(DataFormatError, match="truncated"):
        read_points(path)


@pytest.mark.parametrize("fmt", FORMATS)
def test_empty_cloud(tmp_path, fmt):
    path = write_ply(tmp_path / "empty.ply", np.zeros((0, 3), np.float32), fmt=fmt)
    with pytest.raises(DataFormatError, match=r"empty\.ply.*empty"):
        read_points(path)


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_coordinates(tmp_path, cloud, fmt, bad):
    cloud[7, 1] = bad
    with pytest.raises(DataFormatError, match="vertex 7"):
        read_points(write_ply(tmp_path / "nan.ply", cloud, fmt=fmt))


def test_double_too_large_for_float32_is_rejected(tmp_path, cloud):
    big = cloud.astype(np.float64)
    big[3, 0] = 1e300
    with pytest.raises(DataFormatError, match="vertex 3"):
        read_points(write_ply(tmp_path / "big.ply", big, dtype="f8"))


def test_ascii_row_with_wrong_width_names_the_line(tmp_path, cloud):
    path = write_ply(tmp_path / "w.ply", cloud, fmt="ascii")
    lines = path.read_text().splitlines()
    first = lines.index("end_header") + 1
    lines[first + 4] = "1.0 2.0"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataFormatError, match=rf"line {first + 5}: vertex 4 has 2 values"):
        read_points(path)


def test_ascii_non_number(tmp_path, cloud):
    path = write_ply(tmp_path / "w.ply", cloud, fmt="ascii")
    path.write_text(path.read_text().replace(repr(float(cloud[2, 2])), "abc", 1))
    with pytest.raises(DataFormatError, match="not a number"):
        read_points(path)


@pytest.mark.parametrize("content, problem", [
    (b"", "not a PLY file"),
    (b"hello world\n", "not a PLY file"),
    (b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n",
     "no 'end_header'"),
    (b"ply\nformat weird 1.0\nelement vertex 1\nend_header\n", "unknown format"),
    (b"ply\nformat ascii 2.0\nend_header\n", "unsupported PLY version"),
    (b"ply\nelement vertex 1\nproperty float x\nend_header\n", "no 'format' line"),
    (b"ply\nformat ascii 1.0\nelement vertex -4\nend_header\n", "invalid count"),
    (b"ply\nformat ascii 1.0\nproperty float x\nend_header\n", "before any element"),
    (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
     b"end_header\n1 2\n", "no 'z' property"),
    (b"ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int v\nend_header\n3 0 1 2\n",
     "no 'vertex' element"),
    (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty bogus x\nend_header\n",
     "malformed property"),
    (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
     b"property float z\nend_header", "no data"),
])
def test_malformed_headers(tmp_path, content, problem):
    path = tmp_path / "bad.ply"
    path.write_bytes(content)
    with pytest.raises(DataFormatError, match=problem) as info:
        read_points(path)
    assert str(path) in str(info.value)


def test_missing_file_is_a_format_error_naming_it(tmp_path):
    with pytest.raises(DataFormatError, match="nothere.ply"):
        read_points(tmp_path / "nothere.ply")


def test_crlf_header(tmp_path, cloud):
    path = write_ply(tmp_path / "c.ply", cloud, fmt="ascii")
    path.write_bytes(path.read_bytes().replace(b"\n", b"\r\n"))
    np.testing.assert_array_equal(read_points(path), cloud)
