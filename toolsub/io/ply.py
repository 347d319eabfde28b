"""Read point clouds from PLY files.

>>> points = read_points("data/point_clouds/CUT/cut_1.ply")   # (N, 3) float32

Handles the three PLY formats (``ascii``, ``binary_little_endian``, ``binary_big_endian``),
any number of extra elements before or after the vertices (PCL writes a ``camera`` element,
VCGLIB a ``face`` element) and extra vertex properties (colour, alpha, normals). Only the
``x``, ``y``, ``z`` vertex properties are returned. Anything that is not a well-formed, complete,
finite cloud raises :class:`~toolsub.errors.DataFormatError` naming the file and the problem.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from toolsub.errors import DataFormatError

#: PLY scalar type names (both spellings of the standard) and their numpy codes.
_SCALAR_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}
# A header longer than this is not a PLY header: stop before reading a whole binary file as text.
_MAX_HEADER_BYTES = 1 << 20


@dataclass(frozen=True)
class PlyProperty:
    name: str
    dtype: str                   # numpy code of the value (or of the list items)
    count_dtype: str | None = None  # numpy code of the list length; None for a scalar property


@dataclass(frozen=True)
class PlyElement:
    name: str
    count: int
    properties: tuple[PlyProperty, ...]

    @property
    def has_lists(self) -> bool:
        return any(p.count_dtype is not None for p in self.properties)


@dataclass(frozen=True)
class PlyHeader:
    format: str
    elements: tuple[PlyElement, ...]
    body_offset: int             # byte offset of the first byte after ``end_header\n``


def read_points(path: str | os.PathLike) -> np.ndarray:
    """Return the ``(N, 3)`` float32 vertex coordinates of the PLY file at ``path``.

    Raises :class:`DataFormatError` for a file that is not PLY, a truncated file, a header
    announcing more vertices than the body holds, an empty cloud, or NaN/inf coordinates.
    """
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise DataFormatError(path, f"cannot read the file ({exc.strerror or exc})") from None
    return parse_points(data, path)


def parse_points(data: bytes, path: str | None = None) -> np.ndarray:
    """Like :func:`read_points`, for the bytes of a PLY file; ``path`` names it in errors."""
    header = parse_header(data, path)
    vertex = next((e for e in header.elements if e.name == "vertex"), None)
    if vertex is None:
        raise DataFormatError(path, "the header declares no 'vertex' element")
    names = [p.name for p in vertex.properties]
    for axis in "xyz":
        if axis not in names:
            raise DataFormatError(path, f"the vertex element has no '{axis}' property")
    if vertex.has_lists:
        raise DataFormatError(path, "list properties in the vertex element are not supported")
    if vertex.count == 0:
        raise DataFormatError(path, "the cloud is empty (element vertex 0)")

    if header.format == "ascii":
        columns = _read_ascii_body(data, header, path)
    else:
        columns = _read_binary_body(data, header, path)
    xyz = np.stack([columns[a] for a in "xyz"], axis=1)
    with np.errstate(over="ignore", invalid="ignore"):
        points = xyz.astype(np.float32)
    bad = ~np.isfinite(points).all(axis=1)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise DataFormatError(
            path, f"{int(bad.sum())} vertices have NaN or infinite coordinates "
                  f"(the first is vertex {first}: {xyz[first].tolist()})")
    return np.ascontiguousarray(points)


def parse_header(data: bytes, path: str | None = None) -> PlyHeader:
    """Parse the header of a PLY file given as bytes."""
    if not data.startswith(b"ply"):
        raise DataFormatError(path, "not a PLY file (it does not start with 'ply')", line=1)
    end = data.find(b"end_header", 0, _MAX_HEADER_BYTES)
    if end < 0:
        raise DataFormatError(path, "no 'end_header' line in the first MiB: truncated or not PLY")
    newline = data.find(b"\n", end)
    if newline < 0:
        raise DataFormatError(path, "the file ends right after 'end_header': there is no data")
    try:
        text = data[:end].decode("ascii")
    except UnicodeDecodeError:
        raise DataFormatError(path, "the header contains non-ASCII bytes") from None

    fmt: str | None = None
    elements: list[tuple[str, int, list[PlyProperty]]] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        words = raw.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        keyword = words[0]
        if lineno == 1:
            if words != ["ply"]:
                raise DataFormatError(path, "the first line must be 'ply'", line=1)
        elif keyword == "format":
            if len(words) != 3 or words[1] not in _FORMATS:
                raise DataFormatError(path, f"unknown format line {raw.strip()!r}", line=lineno)
            if words[2] != "1.0":
                raise DataFormatError(path, f"unsupported PLY version {words[2]!r}", line=lineno)
            fmt = words[1]
        elif keyword == "element":
            if len(words) != 3:
                raise DataFormatError(path, f"malformed element line {raw.strip()!r}", line=lineno)
            try:
                count = int(words[2])
            except ValueError:
                count = -1
            if count < 0:
                raise DataFormatError(path, f"element {words[1]!r} has an invalid count "
                                            f"{words[2]!r}", line=lineno)
            elements.append((words[1], count, []))
        elif keyword == "property":
            if not elements:
                raise DataFormatError(path, "a property comes before any element", line=lineno)
            elements[-1][2].append(_parse_property(words, path, lineno))
        else:
            raise DataFormatError(path, f"unexpected header line {raw.strip()!r}", line=lineno)
    if fmt is None:
        raise DataFormatError(path, "the header has no 'format' line")
    return PlyHeader(
        format=fmt,
        elements=tuple(PlyElement(n, c, tuple(p)) for n, c, p in elements),
        body_offset=newline + 1,
    )


def _parse_property(words: list[str], path: str | None, lineno: int) -> PlyProperty:
    if len(words) == 3 and words[1] in _SCALAR_TYPES:
        return PlyProperty(words[2], _SCALAR_TYPES[words[1]])
    if (len(words) == 5 and words[1] == "list"
            and words[2] in _SCALAR_TYPES and words[3] in _SCALAR_TYPES):
        if _SCALAR_TYPES[words[2]][0] == "f":
            raise DataFormatError(path, "a list length cannot be a float type", line=lineno)
        return PlyProperty(words[4], _SCALAR_TYPES[words[3]], _SCALAR_TYPES[words[2]])
    raise DataFormatError(path, f"malformed property line {' '.join(words)!r}", line=lineno)


# --- binary bodies -----------------------------------------------------------------------------

def _read_binary_body(data: bytes, header: PlyHeader, path: str | None) -> dict[str, np.ndarray]:
    order = _FORMATS[header.format]
    offset = header.body_offset
    vertex_columns: dict[str, np.ndarray] = {}
    for element in header.elements:
        if element.has_lists:
            offset = _skip_binary_list_element(data, offset, element, order, path)
        else:
            dtype = np.dtype([(p.name, order + p.dtype) for p in element.properties])
            size = dtype.itemsize * element.count
            if offset + size > len(data):
                present = (len(data) - offset) // max(dtype.itemsize, 1)
                raise DataFormatError(
                    path, f"truncated: the header announces {element.count} {element.name} "
                          f"records but the file holds only {max(present, 0)}")
            table = np.frombuffer(data, dtype=dtype, count=element.count, offset=offset)
            offset += size
        if element.name == "vertex":
            vertex_columns = {a: np.asarray(table[a], dtype=np.float64) for a in "xyz"}
    return vertex_columns


def _skip_binary_list_element(data: bytes, offset: int, element: PlyElement, order: str,
                              path: str | None) -> int:
    """Check an element with list properties (usually faces) is complete; return its end.

    The common case (one list property of constant length, e.g. all triangles) is read in one
    strided view; anything else falls back to a record-by-record walk.
    """
    props = element.properties
    if element.count == 0:
        return offset
    if len(props) == 1:
        prop = props[0]
        count_dtype = np.dtype(order + prop.count_dtype)
        item_dtype = np.dtype(order + prop.dtype)
        if offset + count_dtype.itemsize > len(data):
            raise DataFormatError(path, f"truncated inside the {element.name!r} element")
        first = int(np.frombuffer(data, count_dtype, 1, offset)[0])
        record = np.dtype([("n", count_dtype), ("items", item_dtype, (first,))]) if first > 0 \
            else np.dtype([("n", count_dtype)])
        size = record.itemsize * element.count
        if offset + size <= len(data):
            table = np.frombuffer(data, record, element.count, offset)
            if (table["n"] == first).all():
                return offset + size
    # General walk: one record at a time.
    for index in range(element.count):
        for prop in props:
            if prop.count_dtype is None:
                step = np.dtype(prop.dtype).itemsize
            else:
                count_dtype = np.dtype(order + prop.count_dtype)
                if offset + count_dtype.itemsize > len(data):
                    raise DataFormatError(path, f"truncated at {element.name} record {index} of "
                                                f"{element.count}")
                n = int(np.frombuffer(data, count_dtype, 1, offset)[0])
                if n < 0:
                    raise DataFormatError(path, f"negative list length in {element.name} "
                                                f"record {index}")
                offset += count_dtype.itemsize
                step = n * np.dtype(prop.dtype).itemsize
            if offset + step > len(data):
                raise DataFormatError(path, f"truncated at {element.name} record {index} of "
                                            f"{element.count}")
            offset += step
    return offset


# --- ASCII bodies ------------------------------------------------------------------------------

def _read_ascii_body(data: bytes, header: PlyHeader, path: str | None) -> dict[str, np.ndarray]:
    try:
        body = data[header.body_offset:].decode("ascii")
    except UnicodeDecodeError:
        raise DataFormatError(path, "the ASCII body contains non-ASCII bytes") from None
    lines = body.splitlines()
    # Line numbers in errors count from the top of the file, header included.
    first_body_line = data[:header.body_offset].count(b"\n") + 1
    cursor = 0
    vertex_columns: dict[str, np.ndarray] = {}
    for element in header.elements:
        rows: list[list[str]] = []
        row_lines: list[int] = []   # file line number of each record, for error messages
        while len(rows) < element.count:
            if cursor >= len(lines):
                raise DataFormatError(
                    path, f"truncated: the header announces {element.count} {element.name} "
                          f"records but the file holds only {len(rows)}")
            words = lines[cursor].split()
            cursor += 1
            if words:  # blank lines carry no record
                rows.append(words)
                row_lines.append(first_body_line + cursor - 1)
        if element.name != "vertex":
            continue
        width = len(element.properties)
        for i, words in enumerate(rows):
            if len(words) != width:
                raise DataFormatError(
                    path, f"vertex {i} has {len(words)} values, the header declares {width}",
                    line=row_lines[i])
        try:
            table = np.array(rows, dtype=np.float64)
        except ValueError:
            bad = next(i for i, w in enumerate(rows) if not _all_numbers(w))
            raise DataFormatError(path, f"vertex {bad} has a value that is not a number: "
                                        f"{' '.join(rows[bad])!r}",
                                  line=row_lines[bad]) from None
        names = [p.name for p in element.properties]
        vertex_columns = {a: table[:, names.index(a)] for a in "xyz"}
    return vertex_columns


def _all_numbers(words: list[str]) -> bool:
    try:
        [float(w) for w in words]
    except ValueError:
        return False
    return True

