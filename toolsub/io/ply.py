"""Read point clouds from PLY files.

>>> points = read_points("data/point_clouds/CUT/cut_1.ply")   # (N, 3) float32

Handles the three PLY formats (``ascii``, ``binary_little_endian``, ``binary_big_endian``),
any number of extra elements before or after the vertices (PCL writes a ``camera`` element,
VCGLIB a ``face`` element) and extra vertex properties (colour, alpha, normals). Only the
``x``, ``y``, ``z`` vertex properties are returned. Anything that is not a well-formed, complete,
finite cloud raises :class:`~toolsub.errors.DataFormatError` naming the file and the problem.
"""

from __future__ import annotations

import io
import mmap
import os
import stat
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
    Only the header (at most 1 MiB) is read before the file is known to be a PLY; the body is
    mapped, not read whole, and elements after the vertices are checked for length only.
    """
    path = os.fspath(path)
    try:
        # Looked at before opening: opening a FIFO would block, a device never ends.
        if not stat.S_ISREG(os.stat(path).st_mode):
            if os.path.isdir(path):
                raise DataFormatError(path, "is a folder, not a PLY file")
            raise DataFormatError(path, "not a regular file (a device, pipe or socket)")
        with open(path, "rb") as fh:
            info = os.fstat(fh.fileno())
            if info.st_size == 0:
                raise DataFormatError(path, "not a PLY file (the file is empty)", line=1)
            parse_header(fh.read(min(info.st_size, _MAX_HEADER_BYTES)), path)
            data = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
            try:
                return parse_points(data, path)
            finally:
                try:
                    data.close()
                except BufferError:  # an error's traceback still holds a view: the map is
                    pass             # then closed when that goes
    except IsADirectoryError:
        raise DataFormatError(path, "is a folder, not a PLY file") from None
    except OSError as exc:
        raise DataFormatError(path, f"cannot read the file ({exc.strerror or exc})") from None


def parse_points(data, path: str | None = None) -> np.ndarray:
    """Like :func:`read_points`, for the bytes of a PLY file (``bytes`` or a memory map);
    ``path`` names it in errors."""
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


def parse_header(data, path: str | None = None) -> PlyHeader:
    """Parse the header of a PLY file given as bytes (only its first MiB is looked at)."""
    if not data[:3] == b"ply":
        raise DataFormatError(path, "not a PLY file (it does not start with 'ply')", line=1)
    # The header ends at the first line that *is* end_header (a comment may contain the word).
    limit = min(len(data), _MAX_HEADER_BYTES)
    start, lines = 0, []
    while True:
        newline = data.find(b"\n", start, limit)
        if newline < 0:
            rest = bytes(data[start:limit])
            if rest.strip() == b"end_header":
                raise DataFormatError(path, "the file ends right after 'end_header': there "
                                            "is no data")
            raise DataFormatError(path, "no 'end_header' line in the first MiB: truncated or "
                                        "not PLY")
        line = bytes(data[start:newline])
        start = newline + 1
        if line.strip() == b"end_header":
            break
        lines.append(line)
    try:
        text = b"\n".join(lines).decode("ascii")
    except UnicodeDecodeError:
        raise DataFormatError(path, "the header contains non-ASCII bytes") from None
    body_offset = start

    fmt: str | None = None
    elements: list[tuple[str, int, list[PlyProperty]]] = []
    for lineno, raw in enumerate(text.split("\n"), start=1):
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
            if any(name == words[1] for name, _, _ in elements):
                raise DataFormatError(path, f"element {words[1]!r} is declared twice",
                                      line=lineno)
            elements.append((words[1], count, []))
        elif keyword == "property":
            if not elements:
                raise DataFormatError(path, "a property comes before any element", line=lineno)
            prop = _parse_property(words, path, lineno)
            if any(p.name == prop.name for p in elements[-1][2]):
                raise DataFormatError(path, f"property {prop.name!r} of element "
                                            f"{elements[-1][0]!r} is declared twice",
                                      line=lineno)
            elements[-1][2].append(prop)
        else:
            raise DataFormatError(path, f"unexpected header line {raw.strip()!r}", line=lineno)
    if fmt is None:
        raise DataFormatError(path, "the header has no 'format' line")
    for name, count, props in elements:
        if count and not props:
            raise DataFormatError(path, f"element {name!r} has {count} records but no "
                                        f"properties")
    return PlyHeader(
        format=fmt,
        elements=tuple(PlyElement(n, c, tuple(p)) for n, c, p in elements),
        body_offset=body_offset,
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

def _read_binary_body(data, header: PlyHeader, path: str | None) -> dict[str, np.ndarray]:
    order = _FORMATS[header.format]
    offset = header.body_offset
    seen_vertex = False
    vertex_columns: dict[str, np.ndarray] = {}
    for element in header.elements:
        if element.has_lists:
            # After the vertices only the length matters (faces are never used): a quick check
            # when every list has the same length, no record-by-record walk.
            offset = _skip_binary_list_element(data, offset, element, order, path,
                                               walk=not seen_vertex)
            if offset is None:
                break
            continue
        dtype = np.dtype([(p.name, order + p.dtype) for p in element.properties])
        size = dtype.itemsize * element.count
        if offset + size > len(data):
            present = (len(data) - offset) // max(dtype.itemsize, 1)
            raise DataFormatError(
                path, f"truncated: the header announces {element.count} {element.name} "
                      f"records but the file holds only {max(present, 0)}")
        if element.name == "vertex":
            table = np.frombuffer(data, dtype=dtype, count=element.count, offset=offset)
            with np.errstate(all="ignore"):  # odd values are judged below, not warned about
                vertex_columns = {a: np.array(table[a], dtype=np.float64) for a in "xyz"}
            seen_vertex = True
        offset += size
    return vertex_columns


def _skip_binary_list_element(data, offset: int, element: PlyElement, order: str,
                              path: str | None, walk: bool = True) -> int | None:
    """Check an element with list properties (usually faces) is complete; return its end.

    The common case (one list property of constant length, e.g. all triangles) is read in one
    strided view; anything else is walked record by record, or, with ``walk=False``, left
    unchecked (None: the end is unknown).
    """
    props = element.properties
    if element.count == 0:
        return offset
    # Every record takes at least its fixed-size part: a count the file cannot hold is
    # refused before anything is allocated or walked.
    least = sum(np.dtype(p.count_dtype or p.dtype).itemsize for p in props)
    if offset + least * element.count > len(data):
        raise DataFormatError(path, f"truncated: the header announces {element.count} "
                                    f"{element.name} records, more than the file can hold")
    if len(props) == 1:
        prop = props[0]
        count_dtype = np.dtype(order + prop.count_dtype)
        item_dtype = np.dtype(order + prop.dtype)
        first = int(np.frombuffer(data, count_dtype, 1, offset)[0])
        if first < 0 or offset + count_dtype.itemsize + first * item_dtype.itemsize > len(data):
            raise DataFormatError(path, f"truncated inside the {element.name!r} element (a "
                                        f"list of {first} items)")
        record = np.dtype([("n", count_dtype), ("items", item_dtype, (first,))]) if first > 0 \
            else np.dtype([("n", count_dtype)])
        size = record.itemsize * element.count
        if offset + size <= len(data):
            table = np.frombuffer(data, record, element.count, offset)
            if (table["n"] == first).all():
                return offset + size
        elif not walk:
            raise DataFormatError(path, f"truncated: the header announces {element.count} "
                                        f"{element.name} records but the file holds fewer")
    if not walk:
        return None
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

def _read_ascii_body(data, header: PlyHeader, path: str | None) -> dict[str, np.ndarray]:
    """The vertex columns of an ASCII body, parsed by numpy's C reader.

    Records are lines; the vertex block is found by counting the records of the elements
    before it. Blank lines (which carry no record) and malformed rows send the block to
    :func:`_read_ascii_lines`, slower but exact in its messages.
    """
    before = 0
    vertex = None
    for element in header.elements:
        if element.name == "vertex":
            vertex = element
            break
        before += element.count
    body = np.frombuffer(data, np.uint8, offset=header.body_offset)
    ends = np.flatnonzero(body == 10)
    if len(body) and body[-1] != 10:
        ends = np.append(ends, len(body))   # a last line without a newline
    needed = before + vertex.count
    if len(ends) < needed:
        return _read_ascii_lines(data, header, path)
    starts = np.concatenate([[0], ends[:needed - 1] + 1])
    short = np.flatnonzero(ends[:needed] - starts <= 4)
    if any(not bytes(body[starts[i]:ends[i]]).strip() for i in short):
        return _read_ascii_lines(data, header, path)   # blank lines: count records exactly
    first, last = (starts[before], ends[needed - 1]) if vertex.count else (0, 0)
    block = bytes(body[first:last])
    width = len(vertex.properties)
    try:
        table = np.loadtxt(io.BytesIO(block), dtype=np.float64, ndmin=2, comments=None)
    except ValueError:
        return _read_ascii_lines(data, header, path)
    if table.shape != (vertex.count, width):
        return _read_ascii_lines(data, header, path)
    names = [p.name for p in vertex.properties]
    return {a: table[:, names.index(a)] for a in "xyz"}


def _read_ascii_lines(data, header: PlyHeader, path: str | None) -> dict[str, np.ndarray]:
    """Line by line: the slow path, for blank lines and for exact error messages."""
    try:
        body = bytes(data[header.body_offset:]).decode("ascii")
    except UnicodeDecodeError:
        raise DataFormatError(path, "the ASCII body contains non-ASCII bytes") from None
    lines = body.splitlines()
    # Line numbers in errors count from the top of the file, header included.
    first_body_line = bytes(data[:header.body_offset]).count(b"\n") + 1
    cursor = 0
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
        return {a: table[:, names.index(a)] for a in "xyz"}
    raise DataFormatError(path, "the header declares no 'vertex' element")


def _all_numbers(words: list[str]) -> bool:
    try:
        [float(w) for w in words]
    except ValueError:
        return False
    return True

